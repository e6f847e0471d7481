// PLY vertex reader/writer. The reader handles ASCII and binary little-endian files with any
// element order (list properties of elements before "vertex" are skipped), since ScanNet meshes,
// PCL, Open3D and our own files all differ in the details.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include "hida/core/error.hpp"
#include "hida/core/unaligned.hpp"
#include "hida/core/files.hpp"
#include "hida/core/point_cloud.hpp"

namespace hida {

namespace {

enum class Type { i8, u8, i16, u16, i32, u32, f32, f64 };

bool parse_type(const std::string& s, Type& t) {
  static const struct {
    const char* name;
    Type type;
  } names[] = {
      {"char", Type::i8},   {"int8", Type::i8},     {"uchar", Type::u8},   {"uint8", Type::u8},
      {"short", Type::i16}, {"int16", Type::i16},   {"ushort", Type::u16}, {"uint16", Type::u16},
      {"int", Type::i32},   {"int32", Type::i32},   {"uint", Type::u32},   {"uint32", Type::u32},
      {"float", Type::f32}, {"float32", Type::f32}, {"double", Type::f64}, {"float64", Type::f64},
  };
  for (const auto& n : names)
    if (s == n.name) return t = n.type, true;
  return false;
}

size_t type_size(Type t) {
  switch (t) {
    case Type::i8:
    case Type::u8: return 1;
    case Type::i16:
    case Type::u16: return 2;
    case Type::i32:
    case Type::u32:
    case Type::f32: return 4;
    case Type::f64: return 8;
  }
  return 0;
}

double load(Type t, const uint8_t* p) {
  switch (t) {
    case Type::i8: return load_unaligned<int8_t>(p);
    case Type::u8: return *p;
    case Type::i16: return load_unaligned<int16_t>(p);
    case Type::u16: return load_unaligned<uint16_t>(p);
    case Type::i32: return load_unaligned<int32_t>(p);
    case Type::u32: return load_unaligned<uint32_t>(p);
    case Type::f32: return load_unaligned<float>(p);
    case Type::f64: return load_unaligned<double>(p);
  }
  return 0;
}

struct Property {
  std::string name;
  Type type = Type::f32;
  bool is_list = false;
  Type count_type = Type::u8;
};

struct Element {
  std::string name;
  size_t count = 0;
  std::vector<Property> props;
};

// Where each recognised vertex property goes.
enum class Slot { none, x, y, z, r, g, b, nx, ny, nz, intensity, semantic, instance };

Slot slot_of(const std::string& n) {
  static const struct {
    const char* name;
    Slot slot;
  } names[] = {
      {"x", Slot::x},
      {"y", Slot::y},
      {"z", Slot::z},
      {"red", Slot::r},
      {"green", Slot::g},
      {"blue", Slot::b},
      {"r", Slot::r},
      {"g", Slot::g},
      {"b", Slot::b},
      {"nx", Slot::nx},
      {"ny", Slot::ny},
      {"nz", Slot::nz},
      {"intensity", Slot::intensity},
      {"label", Slot::semantic},
      {"semantic", Slot::semantic},
      {"semantic_id", Slot::semantic},
      {"nyu40", Slot::semantic},
      {"instance", Slot::instance},
      {"instance_id", Slot::instance},
      {"objectId", Slot::instance},
  };
  for (const auto& s : names)
    if (n == s.name) return s.slot;
  return Slot::none;
}

// The fewest bytes one element can occupy in the body: a binary value takes its type's size (a
// list at least its count), an ASCII value at least one character and a separator.
size_t min_element_bytes(const Element& e, bool binary) {
  size_t n = 0;
  for (const Property& p : e.props) n += binary ? type_size(p.is_list ? p.count_type : p.type) : 2;
  return n;
}

// Refuses a count the rest of the file cannot hold, before anything is allocated or looped over
// for it (the last ASCII value may lack its separator, hence the extra byte).
void check_count_fits(const std::string& path, const Element& e, bool binary, size_t avail) {
  const size_t each = min_element_bytes(e, binary);
  if (each == 0) return;
  if (e.count > (avail + (binary ? 0 : 1)) / each)
    fail(
        "%s: header says %zu %s elements but the file is too short for them (the %zu bytes after the header "
        "hold at most %zu)",
        path.c_str(), e.count, e.name.c_str(), avail, (avail + (binary ? 0 : 1)) / each);
}

struct PlyHeader {
  bool binary = false;
  std::vector<Element> elements;
  size_t body = 0;  // offset of the first byte after end_header
};

// Header: lines up to "end_header\n".
PlyHeader parse_ply_header(const std::vector<uint8_t>& data, const std::string& path) {
  PlyHeader h;
  size_t pos = 0;
  auto next_line = [&](std::string& line) {
    const size_t end = std::find(data.begin() + pos, data.end(), uint8_t('\n')) - data.begin();
    if (end >= data.size()) fail("%s: truncated PLY header at byte %zu", path.c_str(), pos);
    line.assign(reinterpret_cast<const char*>(data.data()) + pos, end - pos);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    pos = end + 1;
  };
  std::string line;
  next_line(line);
  if (line != "ply") fail("%s: not a PLY file (no 'ply' magic at byte 0)", path.c_str());
  for (;;) {
    const size_t line_start = pos;
    next_line(line);
    std::istringstream ss(line);
    std::string word;
    ss >> word;
    if (word == "end_header") break;
    if (word == "format") {
      std::string fmt;
      ss >> fmt;
      if (fmt == "binary_little_endian") h.binary = true;
      else if (fmt == "ascii") h.binary = false;
      else
        fail("%s: unsupported PLY format '%s' (ascii and binary_little_endian are read)",
             path.c_str(), fmt.c_str());
    } else if (word == "element") {
      Element e;
      long long count = -1;
      ss >> e.name >> count;
      if (count < 0) fail("%s: bad element line at byte %zu", path.c_str(), line_start);
      e.count = size_t(count);
      h.elements.push_back(e);
    } else if (word == "property") {
      if (h.elements.empty())
        fail("%s: property before any element at byte %zu", path.c_str(), line_start);
      Property p;
      std::string type;
      ss >> type;
      if (type == "list") {
        std::string ct, it;
        ss >> ct >> it >> p.name;
        p.is_list = true;
        if (!parse_type(ct, p.count_type) || !parse_type(it, p.type))
          fail("%s: bad list property at byte %zu", path.c_str(), line_start);
      } else {
        ss >> p.name;
        if (!parse_type(type, p.type))
          fail("%s: unknown property type '%s' at byte %zu", path.c_str(), type.c_str(),
               line_start);
      }
      h.elements.back().props.push_back(p);
    } else if (word != "comment" && word != "obj_info" && !word.empty()) {
      fail("%s: unexpected header line '%s' at byte %zu", path.c_str(), line.c_str(), line_start);
    }
  }

  h.body = pos;
  return h;
}

// Values of a PLY body in file order: read in place when binary, tokenised once when ASCII.
class PlyBody {
 public:
  PlyBody(const std::vector<uint8_t>& data, size_t pos, bool binary, const std::string& path)
      : data_(data), pos_(pos), binary_(binary), path_(path) {
    if (!binary)
      ascii_.str(std::string(reinterpret_cast<const char*>(data.data()) + pos, data.size() - pos));
  }
  double value(Type t, const char* what) {
    if (binary_) {
      const size_t n = type_size(t);
      if (pos_ + n > data_.size())
        fail("%s: truncated PLY body at byte %zu (reading %s)", path_.c_str(), pos_, what);
      const double v = load(t, data_.data() + pos_);
      pos_ += n;
      return v;
    }
    double v;
    if (!(ascii_ >> v))
      fail("%s: truncated or malformed ASCII PLY body (reading %s)", path_.c_str(), what);
    return v;
  }
  size_t bytes_left() const { return data_.size() - std::min(pos_, data_.size()); }

 private:
  const std::vector<uint8_t>& data_;
  size_t pos_;
  bool binary_;
  const std::string& path_;
  std::istringstream ascii_;
};

// An element HIDA does not read (faces before the vertices, say). Lists: count then items.
void skip_element(PlyBody& body, const Element& e, const std::string& path) {
  for (size_t i = 0; i < e.count; ++i)
    for (const Property& p : e.props) {
      const double n = p.is_list ? body.value(p.count_type, e.name.c_str()) : 1;
      if (!(n >= 0 && n < 1e6))
        fail("%s: bad list length in element '%s'", path.c_str(), e.name.c_str());
      for (int k = 0; k < int(n); ++k) body.value(p.type, e.name.c_str());
    }
}

PointCloud read_vertices(PlyBody& body, const Element& e, const std::string& path) {
  PointCloud cloud;
  std::vector<Slot> slots;
  bool has[13] = {};
  for (const Property& p : e.props) {
    slots.push_back(p.is_list ? Slot::none : slot_of(p.name));
    has[int(slots.back())] = true;
  }
  if (!has[int(Slot::x)] || !has[int(Slot::y)] || !has[int(Slot::z)])
    fail("%s: vertex element lacks x, y or z", path.c_str());
  const bool rgb = has[int(Slot::r)] && has[int(Slot::g)] && has[int(Slot::b)];
  const bool normals = has[int(Slot::nx)] && has[int(Slot::ny)] && has[int(Slot::nz)];
  cloud.xyz.resize(e.count);
  if (rgb) cloud.rgb.resize(e.count);
  if (normals) cloud.normals.resize(e.count);
  if (has[int(Slot::intensity)]) cloud.intensity.resize(e.count);
  if (has[int(Slot::semantic)]) cloud.semantic.resize(e.count);
  if (has[int(Slot::instance)]) cloud.instance.resize(e.count);
  for (size_t i = 0; i < e.count; ++i) {
    for (size_t k = 0; k < e.props.size(); ++k) {
      const Property& p = e.props[k];
      if (p.is_list) {
        const double n = body.value(p.count_type, "vertex list");
        for (int j = 0; j < int(n); ++j) body.value(p.type, "vertex list");
        continue;
      }
      const double v = body.value(p.type, "vertex");
      switch (slots[k]) {
        case Slot::x: cloud.xyz[i].x() = float(v); break;
        case Slot::y: cloud.xyz[i].y() = float(v); break;
        case Slot::z: cloud.xyz[i].z() = float(v); break;
        case Slot::r:
          if (rgb) cloud.rgb[i][0] = uint8_t(std::clamp(v, 0.0, 255.0));
          break;
        case Slot::g:
          if (rgb) cloud.rgb[i][1] = uint8_t(std::clamp(v, 0.0, 255.0));
          break;
        case Slot::b:
          if (rgb) cloud.rgb[i][2] = uint8_t(std::clamp(v, 0.0, 255.0));
          break;
        case Slot::nx:
          if (normals) cloud.normals[i].x() = float(v);
          break;
        case Slot::ny:
          if (normals) cloud.normals[i].y() = float(v);
          break;
        case Slot::nz:
          if (normals) cloud.normals[i].z() = float(v);
          break;
        case Slot::intensity: cloud.intensity[i] = float(v); break;
        case Slot::semantic: cloud.semantic[i] = int32_t(v); break;
        case Slot::instance: cloud.instance[i] = int32_t(v); break;
        case Slot::none: break;
      }
    }
  }
  return cloud;
}

}  // namespace

PointCloud read_ply(const std::string& path) {
  const std::vector<uint8_t> data = read_binary_file(path);
  const PlyHeader header = parse_ply_header(data, path);
  PlyBody body(data, header.body, header.binary, path);
  for (const Element& e : header.elements) {
    // Every loop below is bounded by the file's size, not by a count the header claims.
    check_count_fits(path, e, header.binary, body.bytes_left());
    // An element without properties occupies no bytes, whatever its count.
    if (e.name != "vertex") {
      if (!e.props.empty()) skip_element(body, e, path);
      continue;
    }
    return read_vertices(body, e, path);  // later elements (faces) are not needed
  }
  fail("%s: PLY has no vertex element", path.c_str());
}

void write_ply(const std::string& path, const PointCloud& cloud) {
  cloud.validate();
  std::string header = "ply\nformat binary_little_endian 1.0\ncomment written by HIDA\n";
  header += strprintf("element vertex %zu\n", cloud.size());
  header += "property float x\nproperty float y\nproperty float z\n";
  if (cloud.has_rgb()) header += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  if (!cloud.normals.empty()) header += "property float nx\nproperty float ny\nproperty float nz\n";
  if (!cloud.intensity.empty()) header += "property float intensity\n";
  if (!cloud.semantic.empty()) header += "property int semantic\n";
  if (!cloud.instance.empty()) header += "property int instance\n";
  header += "end_header\n";

  std::vector<uint8_t> body;
  const size_t stride = 12 + (cloud.has_rgb() ? 3 : 0) + (cloud.normals.empty() ? 0 : 12) +
                        (cloud.intensity.empty() ? 0 : 4) + (cloud.semantic.empty() ? 0 : 4) +
                        (cloud.instance.empty() ? 0 : 4);
  body.resize(stride * cloud.size());
  uint8_t* p = body.data();
  auto put = [&p](const void* v, size_t n) {
    std::memcpy(p, v, n);
    p += n;
  };
  for (size_t i = 0; i < cloud.size(); ++i) {
    put(cloud.xyz[i].data(), 12);
    if (cloud.has_rgb()) put(cloud.rgb[i].data(), 3);
    if (!cloud.normals.empty()) put(cloud.normals[i].data(), 12);
    if (!cloud.intensity.empty()) put(&cloud.intensity[i], 4);
    if (!cloud.semantic.empty()) put(&cloud.semantic[i], 4);
    if (!cloud.instance.empty()) put(&cloud.instance[i], 4);
  }
  write_file_atomically(path, [&](std::FILE* f) {
    if (std::fwrite(header.data(), 1, header.size(), f) != header.size() ||
        std::fwrite(body.data(), 1, body.size(), f) != body.size())
      fail("%s: short write", path.c_str());
  });
}

}  // namespace hida
