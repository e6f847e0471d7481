// libpng and libjpeg report errors by longjmp. Each decoder keeps the setjmp frame free of
// objects with destructors and turns the stored message into hida::Error after returning.
#include "image_codec.hpp"

#include <csetjmp>
#include <cstdio>
#include <cstring>

#include <jpeglib.h>
#include <png.h>

#include "hida/core/error.hpp"

namespace hida::sensor {

namespace {

struct PngReadState {
  const uint8_t* data;
  size_t size;
  size_t pos;
  char message[256];
};

void png_read_bytes(png_structp png, png_bytep dst, png_size_t n) {
  auto* st = static_cast<PngReadState*>(png_get_io_ptr(png));
  if (n > st->size - st->pos) {
    std::snprintf(st->message, sizeof st->message, "truncated (needed %zu bytes)", n);
    png_longjmp(png, 1);
  }
  std::memcpy(dst, st->data + st->pos, n);
  st->pos += n;
}

void png_on_error(png_structp png, png_const_charp msg) {
  auto* st = static_cast<PngReadState*>(png_get_error_ptr(png));
  if (!st->message[0]) std::snprintf(st->message, sizeof st->message, "%s", msg);
  png_longjmp(png, 1);
}

void png_on_warning(png_structp, png_const_charp) {}

// Returns false with st->message set on error. `out` sized before row reads begin.
bool png_decode_into(PngReadState* st, Image* out) {
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, st, png_on_error, png_on_warning);
  if (!png) return false;
  png_infop info = png_create_info_struct(png);
  png_bytep* volatile rows = nullptr;  // volatile: read after longjmp
  if (!info || setjmp(png_jmpbuf(png))) {
    std::free(const_cast<png_bytep*>(rows));
    png_destroy_read_struct(&png, info ? &info : nullptr, nullptr);
    return false;
  }
  png_set_read_fn(png, st, png_read_bytes);
  png_set_user_limits(png, kMaxImageSide, kMaxImageSide);
  png_read_info(png, info);
  const int color = png_get_color_type(png, info);
  int depth = png_get_bit_depth(png, info);
  if (color == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if (color == PNG_COLOR_TYPE_GRAY && depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  if (png_get_valid(png, info, PNG_INFO_tRNS)) png_set_tRNS_to_alpha(png);
  png_set_strip_alpha(png);
  if (depth == 16) png_set_swap(png);  // network order -> little-endian host order
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  const int w = int(png_get_image_width(png, info));
  const int h = int(png_get_image_height(png, info));
  const int ch = png_get_channels(png, info);
  depth = png_get_bit_depth(png, info);
  if ((ch != 1 && ch != 3) || (depth != 8 && depth != 16)) {
    std::snprintf(st->message, sizeof st->message, "unsupported PNG layout (%d channels, %d bit)",
                  ch, depth);
    png_longjmp(png, 1);
  }
  // Deflate expands at most ~1032:1, so a larger claim than that is a truncated/forged header;
  // refusing it keeps a tiny corrupt file from allocating hundreds of megabytes.
  if (double(w) * h * ch * (depth / 8) > double(st->size) * 1100.0) {
    std::snprintf(st->message, sizeof st->message,
                  "image size %dx%d exceeds what %zu bytes can hold", w, h, st->size);
    png_longjmp(png, 1);
  }
  out->width = w;
  out->height = h;
  out->channels = ch;
  out->bit_depth = depth;
  uint8_t* base;
  if (depth == 16) {
    out->pixels16.resize(size_t(w) * h * ch);
    base = reinterpret_cast<uint8_t*>(out->pixels16.data());
  } else {
    out->pixels8.resize(size_t(w) * h * ch);
    base = out->pixels8.data();
  }
  rows = static_cast<png_bytep*>(std::malloc(sizeof(png_bytep) * size_t(h)));
  if (!rows) png_error(png, "out of memory");
  const size_t stride = size_t(w) * ch * (depth / 8);
  for (int y = 0; y < h; ++y) rows[y] = base + size_t(y) * stride;
  png_read_image(png, const_cast<png_bytep*>(rows));
  png_read_end(png, nullptr);
  std::free(const_cast<png_bytep*>(rows));
  png_destroy_read_struct(&png, &info, nullptr);
  return true;
}

struct JpegError {
  jpeg_error_mgr mgr;
  jmp_buf jump;
  char message[JMSG_LENGTH_MAX];
};

void jpeg_on_error(j_common_ptr cinfo) {
  auto* err = reinterpret_cast<JpegError*>(cinfo->err);
  (*cinfo->err->format_message)(cinfo, err->message);
  longjmp(err->jump, 1);
}

void jpeg_silent(j_common_ptr, int) {}

bool jpeg_decode_into(const uint8_t* data, size_t size, Image* out, JpegError* err) {
  jpeg_decompress_struct cinfo;
  cinfo.err = jpeg_std_error(&err->mgr);
  err->mgr.error_exit = jpeg_on_error;
  err->mgr.emit_message = jpeg_silent;
  if (setjmp(err->jump)) {
    jpeg_destroy_decompress(&cinfo);
    return false;
  }
  jpeg_create_decompress(&cinfo);
  jpeg_mem_src(&cinfo, data, static_cast<unsigned long>(size));
  jpeg_read_header(&cinfo, TRUE);
  cinfo.out_color_space = JCS_RGB;
  if (cinfo.image_width > unsigned(kMaxImageSide) || cinfo.image_height > unsigned(kMaxImageSide) ||
      double(cinfo.image_width) * cinfo.image_height > double(size) * 1000.0) {
    std::snprintf(err->message, sizeof err->message, "image too large");
    jpeg_destroy_decompress(&cinfo);
    return false;
  }
  jpeg_start_decompress(&cinfo);
  out->width = int(cinfo.output_width);
  out->height = int(cinfo.output_height);
  out->channels = 3;
  out->bit_depth = 8;
  out->pixels8.resize(size_t(out->width) * out->height * 3);
  while (cinfo.output_scanline < cinfo.output_height) {
    JSAMPROW row = out->pixels8.data() + size_t(cinfo.output_scanline) * out->width * 3;
    jpeg_read_scanlines(&cinfo, &row, 1);
  }
  jpeg_finish_decompress(&cinfo);
  jpeg_destroy_decompress(&cinfo);
  return true;
}

void png_write_bytes(png_structp png, png_bytep src, png_size_t n) {
  auto* out = static_cast<std::vector<uint8_t>*>(png_get_io_ptr(png));
  out->insert(out->end(), src, src + n);
}

void png_write_error(png_structp png, png_const_charp) { png_longjmp(png, 1); }

bool png_encode_into(const void* pixels, int w, int h, int channels, int depth,
                     std::vector<uint8_t>* out) {
  png_structp png =
      png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, png_write_error, png_on_warning);
  if (!png) return false;
  png_infop info = png_create_info_struct(png);
  if (!info || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, info ? &info : nullptr);
    return false;
  }
  png_set_write_fn(png, out, png_write_bytes, nullptr);
  png_set_IHDR(png, info, png_uint_32(w), png_uint_32(h), depth,
               channels == 1 ? PNG_COLOR_TYPE_GRAY : PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_compression_level(png, 1);
  png_write_info(png, info);
  if (depth == 16) png_set_swap(png);
  const size_t stride = size_t(w) * channels * (depth / 8);
  for (int y = 0; y < h; ++y)
    png_write_row(png, static_cast<png_const_bytep>(pixels) + size_t(y) * stride);
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return true;
}

}  // namespace

void decode_png(std::span<const uint8_t> bytes, const std::string& name, Image& out) {
  PngReadState st{bytes.data(), bytes.size(), 0, {0}};
  if (bytes.size() < 8 || png_sig_cmp(bytes.data(), 0, 8) != 0)
    fail("%s: not a PNG file (bad signature at byte offset 0)", name.c_str());
  if (!png_decode_into(&st, &out))
    fail("%s: PNG error at byte offset %zu: %s", name.c_str(), st.pos,
         st.message[0] ? st.message : "decode failed");
}

void decode_jpeg(std::span<const uint8_t> bytes, const std::string& name, Image& out) {
  JpegError err{};
  if (bytes.size() < 3 || bytes[0] != 0xFF || bytes[1] != 0xD8)
    fail("%s: not a JPEG file (bad signature at byte offset 0)", name.c_str());
  if (!jpeg_decode_into(bytes.data(), bytes.size(), &out, &err))
    fail("%s: JPEG error: %s", name.c_str(), err.message);
}

void decode_image(std::span<const uint8_t> bytes, const std::string& name, Image& out) {
  if (bytes.size() >= 2 && bytes[0] == 0xFF && bytes[1] == 0xD8) decode_jpeg(bytes, name, out);
  else decode_png(bytes, name, out);
}

std::vector<uint8_t> encode_png_gray16(const uint16_t* pixels, int width, int height) {
  std::vector<uint8_t> out;
  if (!png_encode_into(pixels, width, height, 1, 16, &out)) fail("PNG encoding failed");
  return out;
}

std::vector<uint8_t> encode_png_rgb8(const uint8_t* pixels, int width, int height) {
  std::vector<uint8_t> out;
  if (!png_encode_into(pixels, width, height, 3, 8, &out)) fail("PNG encoding failed");
  return out;
}

}  // namespace hida::sensor
