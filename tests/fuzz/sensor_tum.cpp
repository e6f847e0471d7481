// libFuzzer: a TUM folder whose depth.txt / rgb.txt / intrinsics.json / imu.txt are the input
// (split at NUL bytes), with one valid depth PNG the lists may name as depth/1.png.
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>

#include "hida/core/error.hpp"
#include "sensor/image_codec.hpp"
#include "fuzz_source.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  namespace fs = std::filesystem;
  static const fs::path dir =
      fs::temp_directory_path() / ("hida-fuzz-tum-" + std::to_string(::getpid()));
  static bool made = [] {
    fs::create_directories(dir / "depth");
    const std::vector<uint16_t> depth(4 * 3, 1000);
    const auto png = hida::sensor::encode_png_gray16(depth.data(), 4, 3);
    std::ofstream(dir / "depth" / "1.png", std::ios::binary)
        .write(reinterpret_cast<const char*>(png.data()), png.size());
    return true;
  }();
  (void)made;
  const char* names[] = {"depth.txt", "rgb.txt", "intrinsics.json", "imu.txt"};
  size_t at = 0;
  for (const char* name : names) {
    size_t end = at;
    while (end < size && data[end] != 0) ++end;
    if (at < size || std::string(name) == "depth.txt")
      std::ofstream(dir / name, std::ios::binary)
          .write(reinterpret_cast<const char*>(data + std::min(at, size)),
                 std::streamsize(end - std::min(at, size)));
    else fs::remove(dir / name);
    at = end + 1;
  }
  read_first_frames(dir.string(), 4);
  return 0;
}
