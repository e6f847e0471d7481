#include "sim/furniture.hpp"

#include <zip.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <set>

#include "hida/core/error.hpp"
#include "hida/core/log.hpp"

namespace hida::sim {

namespace {

// ---- text helpers --------------------------------------------------------------------------

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r'))
    s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

// Splits off the next whitespace-separated token of `s`.
std::string_view next_token(std::string_view& s) {
  s = trim(s);
  size_t n = 0;
  while (n < s.size() && s[n] != ' ' && s[n] != '\t') ++n;
  const std::string_view t = s.substr(0, n);
  s.remove_prefix(n);
  return t;
}

float parse_float(std::string_view t, const char* what) {
  float v = 0;
  const auto [end, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
  if (ec != std::errc() || end != t.data() + t.size() || !std::isfinite(v))
    fail("%s '%.*s' is not a finite number", what, int(std::min<size_t>(t.size(), 40)), t.data());
  return v;
}

// Calls fn(line) for each line, trimmed; an error fn throws is prefixed with "line N: ".
template <class Fn>
void for_each_line(std::string_view text, Fn&& fn) {
  size_t line = 0;
  while (!text.empty()) {
    const size_t nl = text.find('\n');
    ++line;
    try {
      fn(trim(text.substr(0, nl)));
    } catch (const Error& e) { fail("line %zu: %s", line, e.what()); }
    if (nl == std::string_view::npos) break;
    text.remove_prefix(nl + 1);
  }
}

// ---- zip archives (libzip) ------------------------------------------------------------------

// Largest member read: bigger than any catalogue model, small enough that a damaged archive
// cannot exhaust memory.
constexpr zip_uint64_t kMaxMember = 256u << 20;

class ZipArchive {
 public:
  explicit ZipArchive(const std::string& path) : path_(path) {
    int err = 0;
    zip_ = zip_open(path.c_str(), ZIP_RDONLY, &err);
    if (!zip_) {
      zip_error_t e;
      zip_error_init_with_code(&e, err);
      const std::string msg = zip_error_strerror(&e);
      zip_error_fini(&e);
      fail("%s: not a readable zip archive (%s)", path.c_str(), msg.c_str());
    }
  }
  ~ZipArchive() { zip_discard(zip_); }
  ZipArchive(const ZipArchive&) = delete;
  ZipArchive& operator=(const ZipArchive&) = delete;

  std::vector<std::string> names() const {
    std::vector<std::string> out;
    const zip_int64_t n = zip_get_num_entries(zip_, 0);
    for (zip_int64_t i = 0; i < n; ++i)
      if (const char* name = zip_get_name(zip_, zip_uint64_t(i), 0)) out.emplace_back(name);
    return out;
  }

  std::string read(const std::string& name) const {
    zip_stat_t st;
    if (zip_stat(zip_, name.c_str(), 0, &st) != 0)
      fail("%s: no member %s", path_.c_str(), name.c_str());
    if (!(st.valid & ZIP_STAT_SIZE) || st.size > kMaxMember)
      fail("%s: member %s is too large or has no size", path_.c_str(), name.c_str());
    zip_file_t* f = zip_fopen(zip_, name.c_str(), 0);
    if (!f) fail("%s: cannot open member %s (%s)", path_.c_str(), name.c_str(), zip_strerror(zip_));
    std::string data(size_t(st.size), '\0');
    const zip_int64_t got = zip_fread(f, data.data(), st.size);
    zip_fclose(f);
    if (got != zip_int64_t(st.size))
      fail("%s: member %s is truncated or corrupt", path_.c_str(), name.c_str());
    return data;
  }

 private:
  std::string path_;
  zip_t* zip_ = nullptr;
};

// Folder part of a member path ("a/b/c.obj" -> "a/"), and a relative name resolved against it.
std::string resolve(const std::string& obj_path, std::string_view relative) {
  const size_t slash = obj_path.rfind('/');
  std::string out = slash == std::string::npos ? std::string() : obj_path.substr(0, slash + 1);
  out.append(relative);
  return out;
}

// ---- labels -------------------------------------------------------------------------------

struct Label {
  const char* archive;
  const char* id;
  int32_t nyu40;
  const char* raw_category;
};
constexpr Label kLabels[] = {
#include "sim/furniture_labels.inc"
};

const Label* find_label(const std::string& archive, const std::string& id) {
  for (const Label& l : kLabels)
    if (archive == l.archive && id == l.id) return &l;
  return nullptr;
}

}  // namespace

// ---- readers ----------------------------------------------------------------------------------

std::map<std::string, std::string> parse_properties(std::string_view text) {
  std::map<std::string, std::string> out;
  std::string logical;
  for_each_line(text, [&](std::string_view line) {
    if (logical.empty() && (line.empty() || line[0] == '#' || line[0] == '!')) return;
    size_t backslashes = 0;
    while (backslashes < line.size() && line[line.size() - 1 - backslashes] == '\\') ++backslashes;
    if (backslashes % 2 == 1) {  // an odd number of trailing backslashes continues the line
      logical.append(line.substr(0, line.size() - 1));
      return;
    }
    logical.append(line);
    std::string key, value;
    bool in_value = false;
    for (size_t i = 0; i < logical.size(); ++i) {
      char c = logical[i];
      std::string& dst = in_value ? value : key;
      if (c == '\\' && i + 1 < logical.size()) {
        c = logical[++i];
        if (c == 'u' && i + 4 < logical.size()) {
          unsigned code = 0;
          const auto [end, ec] =
              std::from_chars(logical.data() + i + 1, logical.data() + i + 5, code, 16);
          if (ec == std::errc() && end == logical.data() + i + 5) {
            i += 4;
            // UTF-8 of a BMP code point (names are ASCII with a few accents).
            if (code < 0x80) dst += char(code);
            else if (code < 0x800)
              dst += char(0xc0 | (code >> 6)), dst += char(0x80 | (code & 0x3f));
            else
              dst += char(0xe0 | (code >> 12)), dst += char(0x80 | ((code >> 6) & 0x3f)),
                  dst += char(0x80 | (code & 0x3f));
            continue;
          }
        }
        dst += c == 'n' ? '\n' : c == 't' ? '\t' : c;
        continue;
      }
      if (!in_value && (c == '=' || c == ':')) {
        in_value = true;
        while (i + 1 < logical.size() && (logical[i + 1] == ' ' || logical[i + 1] == '\t')) ++i;
        continue;
      }
      dst += c;
    }
    logical.clear();
    const std::string k(trim(key));
    if (!k.empty()) out[k] = value;
  });
  return out;
}

ObjModel parse_obj(std::string_view text) {
  ObjModel m;
  std::vector<std::array<uint32_t, 3>>* current = &m.triangles_by_material[""];
  std::vector<uint32_t> polygon;
  for_each_line(text, [&](std::string_view line) {
    std::string_view rest = line;
    const std::string_view op = next_token(rest);
    if (op == "v") {
      Eigen::Vector3f v;
      for (int a = 0; a < 3; ++a) {
        const std::string_view t = next_token(rest);
        if (t.empty()) fail("vertex with fewer than 3 coordinates");
        v[a] = parse_float(t, "vertex coordinate");
      }
      m.vertices.push_back(v);
    } else if (op == "f") {
      polygon.clear();
      for (std::string_view t = next_token(rest); !t.empty(); t = next_token(rest)) {
        const std::string_view first = t.substr(0, t.find('/'));
        long long index = 0;
        const auto [end, ec] = std::from_chars(first.data(), first.data() + first.size(), index);
        if (ec != std::errc() || end != first.data() + first.size() || index == 0)
          fail("bad face index '%.*s'", int(std::min<size_t>(first.size(), 40)), first.data());
        const long long count = (long long)m.vertices.size();
        const long long resolved = index > 0 ? index - 1 : count + index;  // negative: relative
        if (resolved < 0 || resolved >= count)
          fail("face index %lld outside the %lld vertices read so far", index, count);
        polygon.push_back(uint32_t(resolved));
      }
      // A face of one or two vertices is a point or an edge (some exporters write lines so):
      // no surface. A fan: exact for the convex polygons CAD exporters write.
      for (size_t i = 1; i + 1 < polygon.size(); ++i)
        current->push_back({polygon[0], polygon[i], polygon[i + 1]});
    } else if (op == "usemtl") {
      current = &m.triangles_by_material[std::string(trim(rest))];
    } else if (op == "mtllib") {
      for (std::string_view t = next_token(rest); !t.empty(); t = next_token(rest))
        m.material_libraries.emplace_back(t);
    }
    // vt, vn, g, o, s, comments: not needed for geometry and colour.
  });
  for (auto it = m.triangles_by_material.begin(); it != m.triangles_by_material.end();)
    it = it->second.empty() ? m.triangles_by_material.erase(it) : std::next(it);
  return m;
}

std::map<std::string, ObjMaterial> parse_mtl(std::string_view text) {
  std::map<std::string, ObjMaterial> out;
  ObjMaterial* current = nullptr;
  for_each_line(text, [&](std::string_view line) {
    std::string_view rest = line;
    const std::string_view op = next_token(rest);
    if (op == "newmtl") {
      current = &out[std::string(trim(rest))];
      return;
    }
    if (!current) return;
    if (op == "Kd") {
      for (int c = 0; c < 3; ++c) {
        const std::string_view t = next_token(rest);
        if (t.empty()) fail("Kd with fewer than 3 values");
        current->diffuse[size_t(c)] = std::clamp(parse_float(t, "Kd"), 0.0f, 1.0f);
      }
    } else if (op == "d") {
      current->opacity = std::clamp(parse_float(next_token(rest), "d"), 0.0f, 1.0f);
    } else if (op == "Tr") {
      current->opacity = 1 - std::clamp(parse_float(next_token(rest), "Tr"), 0.0f, 1.0f);
    }
  });
  return out;
}

std::vector<MeshPart> mesh_parts(const ObjModel& obj,
                                 const std::map<std::string, ObjMaterial>& materials,
                                 const std::array<float, 9>& rotation) {
  Eigen::Matrix3f R;
  R << rotation[0], rotation[1], rotation[2], rotation[3], rotation[4], rotation[5], rotation[6],
      rotation[7], rotation[8];
  // Sweet Home 3D (x right, y up, z front) -> object frame (x front, y = its x, z up).
  Eigen::Matrix3f axes;
  axes << 0, 0, 1, 1, 0, 0, 0, 1, 0;
  const Eigen::Matrix3f to_object = axes * R;
  std::vector<Eigen::Vector3f> v(obj.vertices.size());
  Eigen::AlignedBox3f all;
  std::vector<bool> used(obj.vertices.size(), false);
  for (const auto& [name, tris] : obj.triangles_by_material)
    for (const auto& t : tris)
      for (uint32_t i : t) used[i] = true;
  for (size_t i = 0; i < v.size(); ++i) {
    v[i] = to_object * obj.vertices[i];
    if (used[i]) all.extend(v[i]);
  }
  std::vector<MeshPart> parts;
  if (all.isEmpty()) return parts;
  // Unit frame: footprint [-0.5, 0.5]^2 on z = 0, one unit high. A flat model keeps a
  // millimetre so that no axis divides by zero.
  const Eigen::Vector3f size = all.sizes().cwiseMax(1e-3f);
  const Eigen::Vector3f offset(all.center().x(), all.center().y(), all.min().z());
  for (size_t i = 0; i < v.size(); ++i) v[i] = (v[i] - offset).cwiseQuotient(size);
  for (const auto& [name, tris] : obj.triangles_by_material) {
    Eigen::AlignedBox3f box;
    for (const auto& t : tris)
      for (uint32_t i : t) box.extend(v[i]);
    const Eigen::Vector3f c = box.center(), h = (box.sizes() / 2).cwiseMax(1e-3f);
    auto mesh = std::make_shared<TriangleMesh>();
    std::map<uint32_t, uint32_t> remap;
    for (const auto& t : tris) {
      std::array<uint32_t, 3> out;
      for (int k = 0; k < 3; ++k) {
        auto [it, fresh] = remap.emplace(t[size_t(k)], uint32_t(mesh->vertices.size()));
        if (fresh) mesh->vertices.push_back((v[t[size_t(k)]] - c).cwiseQuotient(h));
        out[size_t(k)] = it->second;
      }
      mesh->triangles.push_back(out);
    }
    MeshPart p;
    p.mesh = std::move(mesh);
    p.center = c.cast<double>();
    p.half = h.cast<double>();
    const auto m = materials.find(name);
    if (m != materials.end()) p.material = m->second;
    parts.push_back(std::move(p));
  }
  return parts;
}

// ---- the catalogue ------------------------------------------------------------------------

const FurnitureCatalogue& FurnitureCatalogue::installed() {
  static const FurnitureCatalogue catalogue = [] {
    const char* env = std::getenv("HIDA_SWEETHOME3D_DIR");
    const std::filesystem::path dir = env && *env ? env : "/usr/share/sweethome3d";
    std::vector<std::string> archives;
    std::error_code ec;
    if (std::filesystem::is_regular_file(dir / "sweethome3d.jar", ec))
      archives.push_back(dir / "sweethome3d.jar");
    std::vector<std::string> libraries;
    for (const auto& e : std::filesystem::directory_iterator(dir / "furniture", ec))
      if (e.path().extension() == ".sh3f") libraries.push_back(e.path());
    std::sort(libraries.begin(), libraries.end());  // the same order on every machine
    if (archives.empty() || libraries.empty())
      fail(
          "the simulator's CAD furniture is missing (%s/sweethome3d.jar and %s/furniture/*.sh3f): install the "
          "Debian packages sweethome3d and sweethome3d-furniture (scripts/install-deps.sh)",
          dir.c_str(), dir.c_str());
    archives.insert(archives.end(), libraries.begin(), libraries.end());
    return FurnitureCatalogue(archives);
  }();
  return catalogue;
}

FurnitureCatalogue::FurnitureCatalogue(const std::vector<std::string>& archives) {
  for (const std::string& path : archives) {
    const std::string base = std::filesystem::path(path).filename();
    try {
      const ZipArchive zip(path);
      for (const std::string& member : zip.names()) {
        if (member.size() < 27 ||
            member.compare(member.size() - 27, 27, "FurnitureCatalog.properties") != 0)
          continue;
        const auto props = parse_properties(zip.read(member));
        auto get = [&](const std::string& key, int i) {
          const auto it = props.find(key + "#" + std::to_string(i));
          return it == props.end() ? std::string() : it->second;
        };
        for (int i = 1;
             props.count("id#" + std::to_string(i)) || props.count("name#" + std::to_string(i));
             ++i) {
          FurnitureModel m;
          m.archive = path;
          m.id = get("id", i).empty() ? get("name", i) : get("id", i);
          m.name = get("name", i);
          const Label* label = find_label(base, m.id);
          if (!label) continue;  // outdoor, a door or window, or not an OBJ: not for rooms
          m.nyu40 = label->nyu40;
          m.raw_category = label->raw_category;
          m.obj_path = get("model", i);
          if (!m.obj_path.empty() && m.obj_path[0] == '/') m.obj_path.erase(0, 1);
          try {
            // Catalogue sizes are centimetres: width (x), depth (z), height (y) in its frame.
            const float w = parse_float(get("width", i), "width"),
                        d = parse_float(get("depth", i), "depth"),
                        h = parse_float(get("height", i), "height");
            if (!(w > 0 && d > 0 && h > 0)) fail("non-positive size");
            m.size_m = Eigen::Vector3d(d, w, h) / 100.0;
            const std::string elevation = get("elevation", i);
            if (!elevation.empty()) m.elevation_m = parse_float(elevation, "elevation") / 100.0;
            const std::string rotation_text = get("modelRotation", i);
            std::string_view rotation = rotation_text;
            if (!rotation.empty())
              for (float& r : m.rotation) r = parse_float(next_token(rotation), "modelRotation");
          } catch (const Error& e) {
            log::warn("%s: furniture %s skipped: %s", path.c_str(), m.id.c_str(), e.what());
            continue;
          }
          models_.push_back(std::move(m));
        }
      }
    } catch (const Error& e) { log::warn("furniture catalogue skipped: %s", e.what()); }
  }
}

std::vector<const FurnitureModel*> FurnitureCatalogue::with_nyu40(int32_t nyu40) const {
  std::vector<const FurnitureModel*> out;
  for (const FurnitureModel& m : models_)
    if (m.nyu40 == nyu40) out.push_back(&m);
  return out;
}

std::shared_ptr<const std::vector<MeshPart>> FurnitureCatalogue::parts(
    const FurnitureModel& model) const {
  {
    const std::lock_guard lock(mutex_);
    const auto it = parts_.find(&model);
    if (it != parts_.end()) return it->second;
  }
  auto parts = std::make_shared<std::vector<MeshPart>>();
  try {
    const ZipArchive zip(model.archive);
    const ObjModel obj = parse_obj(zip.read(model.obj_path));
    std::map<std::string, ObjMaterial> materials;
    for (const std::string& lib : obj.material_libraries) {
      const std::string mtl_path = resolve(model.obj_path, lib);
      try {
        materials.merge(parse_mtl(zip.read(mtl_path)));
      } catch (const Error& e) {
        log::warn("%s: %s: materials skipped, default grey: %s", model.archive.c_str(),
                  mtl_path.c_str(), e.what());
      }
    }
    *parts = mesh_parts(obj, materials, model.rotation);
    if (parts->empty()) fail("no triangles");
  } catch (const Error& e) {
    log::warn("%s: furniture %s (%s) skipped: %s", model.archive.c_str(), model.id.c_str(),
              model.obj_path.c_str(), e.what());
    parts->clear();
  }
  const std::lock_guard lock(mutex_);
  return parts_.emplace(&model, std::move(parts)).first->second;
}

}  // namespace hida::sim
