// read_audio on arbitrary bytes as a WAV file and as a raw file: an error or audio, never a crash.
#include <cstdint>

#include "fuzz/fuzz_input.hpp"
#include "hida/core/error.hpp"
#include "hida/voice/voice.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  for (const char* suffix : {".wav", ".raw"}) {
    try {
      const auto a = hida::voice::read_audio(fuzz_input_file(data, size, suffix));
      (void)hida::voice::resample(a, hida::voice::kCaptureRate);
    } catch (const hida::Error&) {}
  }
  return 0;
}
