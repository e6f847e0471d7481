// PNG (libpng) and JPEG (libjpeg) decoding from memory into the buffers a DepthFrame holds, and
// PNG encoding for fixtures and recordings. Errors become hida::Error naming `name` and, for
// PNG, the byte offset libpng had reached.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace hida::sensor {

// The largest image side the decoders accept (libpng's user limit, the JPEG check), and the
// largest image file read: more than any depth camera gives.
constexpr int kMaxImageSide = 8192;
constexpr uint64_t kMaxImageBytes = uint64_t(256) << 20;

struct Image {
  int width = 0, height = 0;
  int channels = 0;                // 1 (gray) or 3 (RGB)
  int bit_depth = 0;               // 8 or 16
  std::vector<uint8_t> pixels8;    // bit_depth 8: width*height*channels
  std::vector<uint16_t> pixels16;  // bit_depth 16: width*height*channels, host order
};

// Decodes any PNG. 16-bit stays 16-bit; palette/gray-alpha/RGBA become 8-bit gray or RGB.
void decode_png(std::span<const uint8_t> bytes, const std::string& name, Image& out);
void decode_jpeg(std::span<const uint8_t> bytes, const std::string& name, Image& out);
// Decodes by signature (PNG or JPEG).
void decode_image(std::span<const uint8_t> bytes, const std::string& name, Image& out);

std::vector<uint8_t> encode_png_gray16(const uint16_t* pixels, int width, int height);
std::vector<uint8_t> encode_png_rgb8(const uint8_t* pixels, int width, int height);

}  // namespace hida::sensor
