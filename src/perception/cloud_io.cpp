// Cloud files in (PLY, PCD, the shared .npy layout) and the ScanNet submission out.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>

#include "hida/core/error.hpp"
#include "hida/core/files.hpp"
#include "hida/core/labels.hpp"
#include "hida/perception/perception.hpp"
#include "npy.hpp"
#include "pcd.hpp"

namespace fs = std::filesystem;

namespace hida::perception {
namespace {

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::string lower_extension(const fs::path& p) {
  std::string e = p.extension().string();
  for (char& c : e) c = char(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

PointCloud read_npy_cloud(const std::string& path) {
  const NpyArray a = read_npy(path);
  if (a.shape.size() != 2 || a.shape[1] < 3 || a.kind != 'f')
    fail("%s: expected a float (N, 3) or (N, 6) array of x y z [r g b]", path.c_str());
  const size_t n = a.shape[0], cols = a.shape[1];
  PointCloud cloud;
  cloud.xyz.resize(n);
  const bool colour = cols >= 6;
  if (colour) cloud.rgb.resize(n);
  for (size_t i = 0; i < n; ++i) {
    cloud.xyz[i] = Eigen::Vector3f(float(a.get(i * cols)), float(a.get(i * cols + 1)),
                                   float(a.get(i * cols + 2)));
    if (colour)
      for (int c = 0; c < 3; ++c) {
        const double v = a.get(i * cols + 3 + c);
        cloud.rgb[i][c] = uint8_t(std::isfinite(v) ? std::clamp(v, 0.0, 255.0) : 0.0);
      }
  }
  // Labels beside it, as the shared data lays them out.
  if (ends_with(path, "_vert_all.npy")) {
    const std::string stem = path.substr(0, path.size() - std::string("_vert_all.npy").size());
    const std::string sem = stem + "_sem_label_all.npy", ins = stem + "_ins_label_all.npy";
    if (fs::is_regular_file(sem) && fs::is_regular_file(ins)) {
      cloud.semantic = read_npy_labels(sem);
      cloud.instance = read_npy_labels(ins);
      if (cloud.semantic.size() != n || cloud.instance.size() != n)
        fail("%s / %s: %zu and %zu labels for %zu points", sem.c_str(), ins.c_str(),
             cloud.semantic.size(), cloud.instance.size(), n);
    }
  }
  return cloud;
}

}  // namespace

PointCloud read_cloud(const std::string& path) {
  if (fs::is_directory(path)) {
    std::vector<std::string> found;
    for (const auto& e : fs::directory_iterator(path))
      if (ends_with(e.path().filename().string(), "_vert_all.npy"))
        found.push_back(e.path().string());
    if (found.size() != 1)
      fail("%s: a cloud folder must hold exactly one <scene>_vert_all.npy (found %zu)",
           path.c_str(), found.size());
    return read_npy_cloud(found[0]);
  }
  if (!fs::exists(path)) fail("%s: no such file", path.c_str());
  const std::string ext = lower_extension(path);
  PointCloud cloud;
  if (ext == ".ply") {
    cloud = read_ply(path);
  } else if (ext == ".pcd") {
    const std::vector<uint8_t> bytes = read_binary_file(path);
    cloud = parse_pcd(bytes.data(), bytes.size(), path);
  } else if (ext == ".npy") {
    cloud = read_npy_cloud(path);
  } else {
    fail("%s: unknown point-cloud format '%s' (expected .ply, .pcd or .npy)", path.c_str(),
         ext.c_str());
  }
  cloud.validate();
  return cloud;
}

std::string scene_name(const std::string& path) {
  fs::path p(path);
  while (!p.empty() && p.filename().empty()) p = p.parent_path();  // "dir/" -> "dir"
  std::string name = fs::is_directory(p) ? p.filename().string() : p.stem().string();
  for (const char* suffix : {"_vh_clean_2", "_vert_all"})
    if (ends_with(name, suffix)) name.resize(name.size() - std::strlen(suffix));
  return name.empty() ? "scene" : name;
}

std::vector<std::vector<uint32_t>> instance_vertices(const Segmentation& seg) {
  std::vector<std::vector<uint32_t>> out(seg.instances.size());
  std::vector<uint8_t> member(seg.cloud.size());
  for (size_t k = 0; k < seg.instances.size(); ++k) {
    std::fill(member.begin(), member.end(), 0);
    for (uint32_t i : seg.instances[k].points)
      if (i < member.size()) member[i] = 1;
    for (size_t v = 0; v < seg.cloud_index_of_map_point.size(); ++v) {
      const int32_t c = seg.cloud_index_of_map_point[v];
      if (c >= 0 && size_t(c) < member.size() && member[size_t(c)]) out[k].push_back(uint32_t(v));
    }
  }
  return out;
}

void write_submission(const std::string& dir, const std::string& scene, const Segmentation& seg,
                      size_t map_vertex_count) {
  if (seg.cloud_index_of_map_point.size() != map_vertex_count)
    fail("write_submission: the segmentation maps %zu points, the map has %zu",
         seg.cloud_index_of_map_point.size(), map_vertex_count);
  fs::create_directories(fs::path(dir) / "pred_mask");
  const auto masks = instance_vertices(seg);
  std::string list;
  for (size_t k = 0; k < masks.size(); ++k) {
    std::string mask(map_vertex_count * 2, '0');
    for (size_t v = 0; v < map_vertex_count; ++v) mask[2 * v + 1] = '\n';
    for (uint32_t v : masks[k]) mask[2 * size_t(v)] = '1';
    const std::string rel = "pred_mask/" + scene + "_" + std::to_string(k) + ".txt";
    write_text_file_atomically((fs::path(dir) / rel).string(), mask);
    list += strprintf("%s %d %.6f\n", rel.c_str(), kClasses[seg.instances[k].class_index].nyu40_id,
                      seg.instances[k].score);
  }
  write_text_file_atomically((fs::path(dir) / (scene + ".txt")).string(), list);
}

}  // namespace hida::perception
