// libFuzzer: the PNG (libpng) and JPEG (libjpeg) decoders the TUM / Redwood / .sens sources use.
#include <cstdint>

#include "hida/core/error.hpp"
#include "sensor/image_codec.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  hida::sensor::Image image;
  try {
    hida::sensor::decode_image({data, size}, "fuzz.png", image);
  } catch (const hida::Error&) {}
  return 0;
}
