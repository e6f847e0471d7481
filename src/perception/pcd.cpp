#include "pcd.hpp"

#include <cmath>
#include <cstring>
#include <sstream>
#include <vector>

#include "hida/core/error.hpp"
#include "hida/core/unaligned.hpp"

namespace hida::perception {
namespace {

struct Field {
  std::string name;
  int size = 4;
  char type = 'F';  // F, U, I
  int count = 1;
  size_t offset = 0;  // in a binary record
};

double read_value(const uint8_t* p, const Field& f) {
  switch (f.type) {
    case 'F':
      if (f.size == 4) return load_unaligned<float>(p);
      return load_unaligned<double>(p);
    case 'U':
      switch (f.size) {
        case 1: return p[0];
        case 2: return load_unaligned<uint16_t>(p);
        case 4: return load_unaligned<uint32_t>(p);
        default: return double(load_unaligned<uint64_t>(p));
      }
    default:
      switch (f.size) {
        case 1: return int8_t(p[0]);
        case 2: return load_unaligned<int16_t>(p);
        case 4: return load_unaligned<int32_t>(p);
        default: return double(load_unaligned<int64_t>(p));
      }
  }
}

// PCL packs colour as the bytes of a uint32 0x00RRGGBB (stored in a float for "rgb").
std::array<uint8_t, 3> unpack_rgb(const uint8_t* p) {
  const auto v = load_unaligned<uint32_t>(p);
  return {uint8_t(v >> 16), uint8_t(v >> 8), uint8_t(v)};
}

// liblzf's format, every read and write bounds-checked.
void lzf_decompress(const uint8_t* in, size_t in_size, uint8_t* out, size_t out_size,
                    const std::string& origin, size_t at) {
  size_t ip = 0, op = 0;
  while (ip < in_size) {
    const unsigned ctrl = in[ip++];
    if (ctrl < 32) {
      const size_t len = ctrl + 1;
      if (ip + len > in_size || op + len > out_size)
        fail("%s: corrupt LZF data near offset %zu", origin.c_str(), at + ip);
      std::memcpy(out + op, in + ip, len);
      ip += len;
      op += len;
    } else {
      size_t len = ctrl >> 5;
      if (len == 7) {
        if (ip >= in_size) fail("%s: truncated LZF data at offset %zu", origin.c_str(), at + ip);
        len += in[ip++];
      }
      if (ip >= in_size) fail("%s: truncated LZF data at offset %zu", origin.c_str(), at + ip);
      const size_t back = ((ctrl & 0x1f) << 8) + in[ip++] + 1;
      len += 2;
      if (back > op || op + len > out_size)
        fail("%s: corrupt LZF back-reference near offset %zu", origin.c_str(), at + ip);
      for (size_t k = 0; k < len; ++k, ++op) out[op] = out[op - back];
    }
  }
  if (op != out_size)
    fail("%s: LZF data decompressed to %zu bytes, header says %zu", origin.c_str(), op, out_size);
}

// The header, up to and including its DATA line.
struct PcdHeader {
  std::vector<Field> fields;
  size_t points = 0;
  std::string data_kind;  // ascii | binary | binary_compressed
  size_t body = 0;        // offset of the first byte after the header
};

PcdHeader parse_header(const uint8_t* data, size_t size, const std::string& origin) {
  PcdHeader h;
  std::vector<Field>& fields = h.fields;
  size_t width = 0, height = 1, points = 0;
  bool have_points = false;
  std::string& data_kind = h.data_kind;
  size_t pos = 0;
  while (data_kind.empty()) {
    if (pos >= size) fail("%s: header ends without a DATA line (offset %zu)", origin.c_str(), pos);
    const uint8_t* nl = static_cast<const uint8_t*>(std::memchr(data + pos, '\n', size - pos));
    const size_t end = nl ? size_t(nl - data) : size;
    std::string line(reinterpret_cast<const char*>(data + pos), end - pos);
    const size_t line_at = pos;
    pos = end + 1;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    std::string key;
    ss >> key;
    std::vector<std::string> vals;
    for (std::string v; ss >> v;) vals.push_back(v);
    auto to_size = [&](const std::string& v) {
      char* e = nullptr;
      const unsigned long long x = std::strtoull(v.c_str(), &e, 10);
      if (v.empty() || *e || v[0] == '-' || x > (1ull << 40))
        fail("%s: bad number '%s' in %s line at offset %zu", origin.c_str(), v.c_str(), key.c_str(),
             line_at);
      return size_t(x);
    };
    if (key == "FIELDS" || key == "COLUMNS") {
      fields.clear();
      for (auto& v : vals) fields.push_back({v});
    } else if (key == "SIZE" || key == "TYPE" || key == "COUNT") {
      if (vals.size() != fields.size())
        fail("%s: %s has %zu entries for %zu fields (offset %zu)", origin.c_str(), key.c_str(),
             vals.size(), fields.size(), line_at);
      for (size_t i = 0; i < vals.size(); ++i) {
        if (key == "TYPE") {
          if (vals[i].size() != 1 || std::string("FUI").find(vals[i][0]) == std::string::npos)
            fail("%s: unknown TYPE '%s' (offset %zu)", origin.c_str(), vals[i].c_str(), line_at);
          fields[i].type = vals[i][0];
        } else if (key == "SIZE") {
          const size_t s = to_size(vals[i]);
          if (s != 1 && s != 2 && s != 4 && s != 8)
            fail("%s: SIZE %zu is not 1, 2, 4 or 8 (offset %zu)", origin.c_str(), s, line_at);
          fields[i].size = int(s);
        } else {
          const size_t c = to_size(vals[i]);
          if (c < 1 || c > 4096)
            fail("%s: COUNT %zu out of range (offset %zu)", origin.c_str(), c, line_at);
          fields[i].count = int(c);
        }
      }
    } else if (key == "WIDTH" && vals.size() == 1) {
      width = to_size(vals[0]);
    } else if (key == "HEIGHT" && vals.size() == 1) {
      height = to_size(vals[0]);
    } else if (key == "POINTS" && vals.size() == 1) {
      points = to_size(vals[0]);
      have_points = true;
    } else if (key == "DATA" && vals.size() == 1) {
      data_kind = vals[0];
    } else if (key != "VERSION" && key != "VIEWPOINT") {
      fail("%s: unknown header line '%s' at offset %zu", origin.c_str(), key.c_str(), line_at);
    }
  }
  if (!have_points) {
    if (height && width > (size_t(1) << 40) / height)
      fail("%s: WIDTH x HEIGHT overflows", origin.c_str());
    points = width * height;
  }
  h.points = points;
  h.body = pos;
  return h;
}

// Where each field sits in a record, and which fields HIDA reads (-1: absent).
struct PcdLayout {
  size_t record = 0;  // bytes per point in the binary layout
  int x = -1, y = -1, z = -1, rgb = -1, nx = -1, ny = -1, nz = -1, intensity = -1, label = -1;
  bool has_normals() const { return nx >= 0 && ny >= 0 && nz >= 0; }
};

// Sets each field's offset in a binary record and finds the fields HIDA reads.
PcdLayout lay_out(std::vector<Field>& fields, const std::string& origin) {
  PcdLayout l;
  for (size_t i = 0; i < fields.size(); ++i) {
    Field& f = fields[i];
    if (f.type == 'F' && f.size != 4 && f.size != 8)
      fail("%s: float field %s has SIZE %d", origin.c_str(), f.name.c_str(), f.size);
    f.offset = l.record;
    l.record += size_t(f.size) * f.count;
    const std::string& n = f.name;
    const int k = int(i);
    if (n == "x") l.x = k;
    else if (n == "y") l.y = k;
    else if (n == "z") l.z = k;
    else if ((n == "rgb" || n == "rgba") && f.size == 4) l.rgb = k;
    else if (n == "normal_x") l.nx = k;
    else if (n == "normal_y") l.ny = k;
    else if (n == "normal_z") l.nz = k;
    else if (n == "intensity") l.intensity = k;
    else if (n == "label") l.label = k;
  }
  if (l.x < 0 || l.y < 0 || l.z < 0) fail("%s: no x y z fields", origin.c_str());
  return l;
}

// binary_compressed: the LZF block after the header, decompressed and checked against the
// header's point count. Its layout is field-major (all points' field 0, then field 1, ...).
std::vector<uint8_t> decompress_body(const uint8_t* data, size_t size, const PcdHeader& h,
                                     size_t record, const std::string& origin) {
  const size_t pos = h.body, remaining = pos <= size ? size - pos : 0;
  if (remaining < 8)
    fail("%s: truncated binary_compressed sizes at offset %zu", origin.c_str(), pos);
  const auto compressed = load_unaligned<uint32_t>(data + pos);
  const auto uncompressed = load_unaligned<uint32_t>(data + pos + 4);
  if (compressed > remaining - 8)
    fail("%s: compressed block of %u bytes runs past the end of the file (offset %zu)",
         origin.c_str(), compressed, pos);
  if (record == 0 || uncompressed != h.points * record)
    fail("%s: uncompressed size %u does not match %zu points of %zu bytes (offset %zu)",
         origin.c_str(), uncompressed, h.points, record, pos + 4);
  // LZF expands at most ~ 264x (a 3-byte back-reference emits up to 264 bytes): a bigger claim is corrupt.
  if (uint64_t(uncompressed) > uint64_t(compressed) * 270 + 64)
    fail("%s: implausible uncompressed size %u for %u compressed bytes", origin.c_str(),
         uncompressed, compressed);
  std::vector<uint8_t> raw(uncompressed);
  lzf_decompress(data + pos + 8, compressed, raw.data(), raw.size(), origin, pos + 8);
  return raw;
}

// One point of an ascii body into `rec` (the binary record layout); `p` moves past it.
void read_ascii_point(const char*& p, const char* end, const std::vector<Field>& fields,
                      std::vector<uint8_t>& rec, size_t i, size_t points, const uint8_t* data,
                      const std::string& origin) {
  for (const Field& f : fields) {
    for (int c = 0; c < f.count; ++c) {
      while (p < end && (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r')) ++p;
      const char* tok = p;
      while (p < end && !(*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r')) ++p;
      if (tok == p)
        fail("%s: ascii data ends after %zu of %zu points (offset %zu)", origin.c_str(), i, points,
             size_t(tok - reinterpret_cast<const char*>(data)));
      std::string t(tok, p);
      char* e = nullptr;
      uint8_t* dst = rec.data() + f.offset + size_t(c) * f.size;
      if (f.type == 'F') {
        const double v = std::strtod(t.c_str(), &e);
        if (f.size == 4) {
          const float fv = float(v);
          std::memcpy(dst, &fv, 4);
        } else std::memcpy(dst, &v, 8);
      } else if (f.type == 'U' && f.size == 4 && (f.name == "rgb" || f.name == "rgba")) {
        const uint32_t v = uint32_t(std::strtoul(t.c_str(), &e, 10));
        std::memcpy(dst, &v, 4);
      } else {
        const long long v = std::strtoll(t.c_str(), &e, 10);
        std::memcpy(dst, &v, f.size);  // little-endian: the low bytes
      }
      if (!e || *e)
        fail("%s: bad number '%s' at offset %zu", origin.c_str(), t.c_str(),
             size_t(tok - reinterpret_cast<const char*>(data)));
    }
  }
}

}  // namespace

PointCloud parse_pcd(const uint8_t* data, size_t size, const std::string& origin) {
  PcdHeader header = parse_header(data, size, origin);
  const PcdLayout l = lay_out(header.fields, origin);
  const std::vector<Field>& fields = header.fields;
  const size_t points = header.points, pos = header.body, record = l.record;
  const std::string& data_kind = header.data_kind;

  // Never trust the header's point count further than the bytes present.
  const size_t remaining = pos <= size ? size - pos : 0;
  if (data_kind == "binary" && (record == 0 || points > remaining / record))
    fail("%s: %zu points of %zu bytes need more than the %zu bytes after the header (offset %zu)",
         origin.c_str(), points, record, remaining, pos);
  if (data_kind == "ascii" && points > remaining / 2 + 1)
    fail("%s: %zu points cannot fit in the %zu bytes after the header (offset %zu)", origin.c_str(),
         points, remaining, pos);

  PointCloud cloud;
  cloud.xyz.resize(points);
  if (l.rgb >= 0) cloud.rgb.resize(points);
  if (l.has_normals()) cloud.normals.resize(points);
  if (l.intensity >= 0) cloud.intensity.resize(points);
  if (l.label >= 0) {
    cloud.semantic.resize(points);
    cloud.instance.assign(points, 0);
  }

  // Stores point i; at(i, f) gives the bytes of field f's first component (either layout).
  auto store = [&](size_t i, auto&& at) {
    auto value = [&](int f) { return read_value(at(i, f), fields[f]); };
    cloud.xyz[i] = Eigen::Vector3f(float(value(l.x)), float(value(l.y)), float(value(l.z)));
    if (l.rgb >= 0) cloud.rgb[i] = unpack_rgb(at(i, l.rgb));
    if (l.has_normals())
      cloud.normals[i] =
          Eigen::Vector3f(float(value(l.nx)), float(value(l.ny)), float(value(l.nz)));
    if (l.intensity >= 0) cloud.intensity[i] = float(value(l.intensity));
    if (l.label >= 0) {
      const double v = value(l.label);
      cloud.semantic[i] = std::isfinite(v) && std::fabs(v) < 2e9 ? int32_t(v) : 0;
    }
  };

  if (data_kind == "binary") {
    const uint8_t* base = data + pos;
    for (size_t i = 0; i < points; ++i)
      store(i, [&](size_t j, int f) { return base + j * record + fields[f].offset; });
  } else if (data_kind == "binary_compressed") {
    const std::vector<uint8_t> raw = decompress_body(data, size, header, record, origin);
    std::vector<size_t> field_start(fields.size());
    size_t acc = 0;
    for (size_t f = 0; f < fields.size(); ++f) {
      field_start[f] = acc;
      acc += points * size_t(fields[f].size) * fields[f].count;
    }
    for (size_t i = 0; i < points; ++i)
      store(i, [&](size_t j, int f) {
        return raw.data() + field_start[f] + j * size_t(fields[f].size) * fields[f].count;
      });
  } else if (data_kind == "ascii") {
    const char* p = reinterpret_cast<const char*>(data + pos);
    const char* end = reinterpret_cast<const char*>(data + size);
    std::vector<uint8_t> rec(record);
    for (size_t i = 0; i < points; ++i) {
      read_ascii_point(p, end, fields, rec, i, points, data, origin);
      store(i, [&](size_t, int f) { return rec.data() + fields[f].offset; });
    }
  } else {
    fail("%s: unknown DATA kind '%s'", origin.c_str(), data_kind.c_str());
  }
  return cloud;
}

}  // namespace hida::perception
