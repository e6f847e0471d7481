#include "npy.hpp"

#include <cstring>
#include <limits>

#include "hida/core/error.hpp"
#include "hida/core/files.hpp"
#include "hida/core/unaligned.hpp"

namespace hida::perception {

size_t NpyArray::count() const {
  size_t n = 1;
  for (size_t d : shape) n *= d;
  return n;
}

double NpyArray::get(size_t i) const {
  const uint8_t* p = bytes.data() + i * item_size;
  switch (kind) {
    case 'f':
      if (item_size == 4) return load_unaligned<float>(p);
      return load_unaligned<double>(p);
    case 'i':
      switch (item_size) {
        case 1: return int8_t(p[0]);
        case 2: return load_unaligned<int16_t>(p);
        case 4: return load_unaligned<int32_t>(p);
        default: return double(load_unaligned<int64_t>(p));
      }
    default:  // 'u', 'b'
      switch (item_size) {
        case 1: return p[0];
        case 2: return load_unaligned<uint16_t>(p);
        case 4: return load_unaligned<uint32_t>(p);
        default: return double(load_unaligned<uint64_t>(p));
      }
  }
}

namespace {

// Value of `key` in the header dict, as the raw text up to the next top-level ',' or '}'.
std::string dict_value(const std::string& header, const char* key, const std::string& origin) {
  const std::string k1 = std::string("'") + key + "'";
  size_t pos = header.find(k1);
  if (pos == std::string::npos) fail("%s: npy header has no %s", origin.c_str(), k1.c_str());
  pos = header.find(':', pos + k1.size());
  if (pos == std::string::npos) fail("%s: npy header: no ':' after %s", origin.c_str(), k1.c_str());
  ++pos;
  int depth = 0;
  size_t end = pos;
  for (; end < header.size(); ++end) {
    const char c = header[end];
    if (c == '(') ++depth;
    else if (c == ')') --depth;
    else if ((c == ',' || c == '}') && depth == 0) break;
  }
  std::string v = header.substr(pos, end - pos);
  const size_t b = v.find_first_not_of(" \t"), e = v.find_last_not_of(" \t");
  return b == std::string::npos ? "" : v.substr(b, e - b + 1);
}

}  // namespace

NpyArray parse_npy(const uint8_t* data, size_t size, const std::string& origin) {
  if (size < 10 || std::memcmp(data, "\x93NUMPY", 6) != 0)
    fail("%s: not a .npy file (bad magic at offset 0)", origin.c_str());
  const int major = data[6];
  size_t header_len, header_start;
  if (major == 1) {
    header_len = data[8] | (size_t(data[9]) << 8);
    header_start = 10;
  } else if (major == 2 || major == 3) {
    if (size < 12) fail("%s: truncated npy header at offset %zu", origin.c_str(), size);
    header_len =
        data[8] | (size_t(data[9]) << 8) | (size_t(data[10]) << 16) | (size_t(data[11]) << 24);
    header_start = 12;
  } else {
    fail("%s: unsupported npy format version %d (offset 6)", origin.c_str(), major);
  }
  if (header_len > size - header_start)
    fail("%s: npy header of %zu bytes runs past the end of the file (offset %zu)", origin.c_str(),
         header_len, header_start);
  const std::string header(reinterpret_cast<const char*>(data + header_start), header_len);
  const size_t data_start = header_start + header_len;

  NpyArray a;
  const std::string descr = dict_value(header, "descr", origin);
  if (descr.size() < 5 || (descr[0] != '\'' && descr[0] != '"'))
    fail("%s: npy descr %s is not a simple dtype", origin.c_str(), descr.c_str());
  const char order = descr[1], kind = descr[2];
  const std::string digits = descr.substr(3, descr.size() - 4);
  if (order == '>')
    fail("%s: big-endian npy arrays are not supported (descr %s)", origin.c_str(), descr.c_str());
  if (order != '<' && order != '|' && order != '=')
    fail("%s: npy descr %s: unknown byte order", origin.c_str(), descr.c_str());
  if (digits != "1" && digits != "2" && digits != "4" && digits != "8")
    fail("%s: npy descr %s: unsupported item size", origin.c_str(), descr.c_str());
  a.item_size = digits[0] - '0';
  a.kind = kind;
  if (!(kind == 'i' || kind == 'u' || kind == 'b' ||
        (kind == 'f' && (a.item_size == 4 || a.item_size == 8))))
    fail("%s: npy dtype %s is not supported", origin.c_str(), descr.c_str());
  if (dict_value(header, "fortran_order", origin) != "False")
    fail("%s: Fortran-order npy arrays are not supported", origin.c_str());
  const std::string shape = dict_value(header, "shape", origin);
  if (shape.size() < 2 || shape.front() != '(' || shape.back() != ')')
    fail("%s: npy shape %s malformed", origin.c_str(), shape.c_str());
  size_t count = 1;
  const std::string inner = shape.substr(1, shape.size() - 2);
  size_t pos = 0;
  while (pos < inner.size()) {
    while (pos < inner.size() && (inner[pos] == ' ' || inner[pos] == ',')) ++pos;
    if (pos >= inner.size()) break;
    size_t dim = 0, digits_seen = 0;
    while (pos < inner.size() && inner[pos] >= '0' && inner[pos] <= '9') {
      if (dim > (std::numeric_limits<size_t>::max() - 9) / 10)
        fail("%s: npy shape %s overflows", origin.c_str(), shape.c_str());
      dim = dim * 10 + size_t(inner[pos++] - '0');
      ++digits_seen;
    }
    if (!digits_seen) fail("%s: npy shape %s malformed", origin.c_str(), shape.c_str());
    if (dim != 0 && count > std::numeric_limits<size_t>::max() / dim)
      fail("%s: npy shape %s overflows", origin.c_str(), shape.c_str());
    count *= dim;
    a.shape.push_back(dim);
  }
  const size_t available = size - data_start;
  if (count > available / size_t(a.item_size) || count * a.item_size != available)
    fail("%s: npy shape %s needs %s bytes of data but the file has %zu after offset %zu",
         origin.c_str(), shape.c_str(),
         count > available / size_t(a.item_size) ? "more"
                                                 : std::to_string(count * a.item_size).c_str(),
         available, data_start);
  a.bytes.assign(data + data_start, data + size);
  return a;
}

NpyArray read_npy(const std::string& path) {
  const std::vector<uint8_t> bytes = read_binary_file(path);
  return parse_npy(bytes.data(), bytes.size(), path);
}

std::vector<int32_t> read_npy_labels(const std::string& path) {
  const NpyArray a = read_npy(path);
  if (a.shape.size() != 1 || a.kind == 'f') fail("%s: expected a 1-d integer array", path.c_str());
  std::vector<int32_t> out(a.count());
  for (size_t i = 0; i < out.size(); ++i) {
    const double v = a.get(i);
    if (v < std::numeric_limits<int32_t>::min() || v > std::numeric_limits<int32_t>::max())
      fail("%s: label %.0f at element %zu is outside int32", path.c_str(), v, i);
    out[i] = int32_t(v);
  }
  return out;
}

}  // namespace hida::perception
