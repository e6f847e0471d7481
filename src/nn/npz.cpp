#include "nn/npz.hpp"

#include <zlib.h>

#include <cstring>

#include "hida/core/error.hpp"
#include "hida/core/files.hpp"

namespace hida::nn {
namespace {

void put16(std::vector<uint8_t>& b, uint32_t v) {
  b.push_back(v & 0xff);
  b.push_back((v >> 8) & 0xff);
}
void put32(std::vector<uint8_t>& b, uint32_t v) {
  put16(b, v & 0xffff);
  put16(b, v >> 16);
}

}  // namespace

std::vector<uint8_t> npy_bytes(const NpyArray& a) {
  int64_t count = 1;
  std::string shape = "(";
  for (size_t i = 0; i < a.shape.size(); ++i) {
    shape +=
        std::to_string(a.shape[i]) + (a.shape.size() == 1 || i + 1 < a.shape.size() ? "," : "");
    if (i + 1 < a.shape.size()) shape += " ";
    count *= a.shape[i];
  }
  shape += ")";
  if (count != static_cast<int64_t>(a.data.size()))
    fail("npy '%s': shape holds %lld values but %zu given", a.name.c_str(),
         static_cast<long long>(count), a.data.size());
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': " + shape + ", }";
  header.append(63 - (10 + header.size()) % 64, ' ');  // data starts 64-byte aligned
  header += '\n';
  std::vector<uint8_t> out = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0};
  put16(out, static_cast<uint32_t>(header.size()));
  out.insert(out.end(), header.begin(), header.end());
  const auto* d = reinterpret_cast<const uint8_t*>(a.data.data());
  out.insert(out.end(), d, d + a.data.size() * sizeof(float));
  return out;
}

void write_npz(const std::string& path, const std::vector<NpyArray>& arrays) {
  std::vector<uint8_t> zip, central;
  for (const NpyArray& a : arrays) {
    const std::vector<uint8_t> body = npy_bytes(a);
    if (body.size() >= 0xFFFFFFFFu || zip.size() >= 0xFFFFFFFFu - body.size())
      fail("%s: array '%s' too large for a non-zip64 archive", path.c_str(), a.name.c_str());
    const std::string name = a.name + ".npy";
    const uint32_t crc = uint32_t(::crc32(0L, body.data(), uInt(body.size())));
    const uint32_t offset = static_cast<uint32_t>(zip.size());
    auto common = [&](std::vector<uint8_t>& b) {
      put16(b, 20);    // version needed
      put16(b, 0);     // flags
      put16(b, 0);     // store
      put16(b, 0);     // time
      put16(b, 0x21);  // date 1980-01-01
      put32(b, crc);
      put32(b, static_cast<uint32_t>(body.size()));
      put32(b, static_cast<uint32_t>(body.size()));
      put16(b, static_cast<uint32_t>(name.size()));
      put16(b, 0);  // extra
    };
    put32(zip, 0x04034b50);
    common(zip);
    zip.insert(zip.end(), name.begin(), name.end());
    zip.insert(zip.end(), body.begin(), body.end());
    put32(central, 0x02014b50);
    put16(central, 20);  // version made by
    common(central);
    put16(central, 0);  // comment
    put16(central, 0);  // disk
    put16(central, 0);  // internal attributes
    put32(central, 0);  // external attributes
    put32(central, offset);
    central.insert(central.end(), name.begin(), name.end());
  }
  const uint32_t cd_offset = static_cast<uint32_t>(zip.size());
  zip.insert(zip.end(), central.begin(), central.end());
  put32(zip, 0x06054b50);
  put16(zip, 0);
  put16(zip, 0);
  put16(zip, static_cast<uint32_t>(arrays.size()));
  put16(zip, static_cast<uint32_t>(arrays.size()));
  put32(zip, static_cast<uint32_t>(central.size()));
  put32(zip, cd_offset);
  put16(zip, 0);
  write_file_atomically(path, [&](std::FILE* f) {
    if (std::fwrite(zip.data(), 1, zip.size(), f) != zip.size())
      fail("%s: write failed", path.c_str());
  });
}

NpyArray read_npy(const std::string& path) {
  const std::vector<uint8_t> b = read_binary_file(path);
  const char* f = path.c_str();
  if (b.size() < 10 || std::memcmp(b.data(), "\x93NUMPY", 6) != 0) fail("%s: not a .npy file", f);
  const int major = b[6];
  size_t hlen = 0, start = 0;
  if (major == 1) {
    hlen = b[8] | (b[9] << 8);
    start = 10;
  } else if (major == 2 || major == 3) {
    if (b.size() < 12) fail("%s: truncated .npy header", f);
    hlen = b[8] | (b[9] << 8) | (size_t(b[10]) << 16) | (size_t(b[11]) << 24);
    start = 12;
  } else {
    fail("%s: unsupported .npy version %d", f, major);
  }
  if (start + hlen > b.size()) fail("%s: header of %zu bytes exceeds the file", f, hlen);
  const std::string h(b.begin() + static_cast<long>(start),
                      b.begin() + static_cast<long>(start + hlen));
  size_t item = 0;
  if (h.find("'<f4'") != std::string::npos) item = 4;
  else if (h.find("'<f8'") != std::string::npos) item = 8;
  else fail("%s: dtype is not <f4 or <f8 (header %s)", f, h.c_str());
  if (h.find("'fortran_order': False") == std::string::npos) fail("%s: not C order", f);
  const size_t s0 = h.find("'shape': (");
  const size_t s1 = h.find(')', s0);
  if (s0 == std::string::npos || s1 == std::string::npos) fail("%s: no shape in header", f);
  NpyArray a;
  int64_t count = 1;
  for (size_t p = s0 + 10; p < s1;) {
    while (p < s1 && (h[p] == ' ' || h[p] == ',')) ++p;
    if (p >= s1) break;
    a.shape.push_back(std::strtoll(h.c_str() + p, nullptr, 10));
    count *= a.shape.back();
    while (p < s1 && h[p] != ',') ++p;
  }
  const size_t data = start + hlen;
  if (count < 0 || b.size() - data < static_cast<size_t>(count) * item)
    fail("%s: %lld values of %zu bytes do not fit the %zu data bytes", f,
         static_cast<long long>(count), item, b.size() - data);
  a.data.resize(static_cast<size_t>(count));
  for (int64_t i = 0; i < count; ++i) {
    if (item == 4) {
      std::memcpy(&a.data[i], &b[data + 4 * i], 4);
    } else {
      double v;
      std::memcpy(&v, &b[data + 8 * i], 8);
      a.data[i] = static_cast<float>(v);
    }
  }
  return a;
}

}  // namespace hida::nn
