// Pre-processing: drop non-finite points, downsample evenly (voxel grid, only above
// max_points), remove isolated points (neighbour count on a voxel hash), find the floor and
// level the cloud so that z is up and the floor is z = 0.
#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>

#include "hida/core/error.hpp"
#include "hida/core/log.hpp"
#include "hida/perception/perception.hpp"
#include "pcl_stages.hpp"
#include "voxel_hash.hpp"

namespace hida::perception {
namespace {

// Farther than this from the origin is a corrupt coordinate, not a room.
constexpr float kMaxCoordinate = 1.0e5f;

bool usable(const Eigen::Vector3f& p) {
  return p.allFinite() && p.cwiseAbs().maxCoeff() < kMaxCoordinate;
}

// One point per occupied cell: centroid xyz, mean colour / intensity / normal, labels of the
// cell's first point. `rep` maps each input index to its cell (output point).
PointCloud voxel_downsample(const PointCloud& in, const std::vector<uint32_t>& idx, float cell,
                            std::vector<int32_t>& rep) {
  CellBuckets b;
  b.build(in.xyz, idx, cell);
  const size_t m = b.cells.size();
  PointCloud out;
  out.xyz.assign(m, Eigen::Vector3f::Zero());
  std::vector<Eigen::Vector3f> rgb_sum(in.has_rgb() ? m : 0, Eigen::Vector3f::Zero());
  if (!in.intensity.empty()) out.intensity.assign(m, 0.f);
  if (!in.normals.empty()) out.normals.assign(m, Eigen::Vector3f::Zero());
  if (!in.semantic.empty()) out.semantic.resize(m);
  if (!in.instance.empty()) out.instance.resize(m);
  std::vector<uint32_t> count(m, 0);
  for (size_t k = 0; k < idx.size(); ++k) {
    const uint32_t i = idx[k];
    const int32_t c = b.cell_of_point[k];
    rep[i] = c;
    out.xyz[c] += in.xyz[i];
    if (!rgb_sum.empty()) rgb_sum[c] += Eigen::Vector3f(in.rgb[i][0], in.rgb[i][1], in.rgb[i][2]);
    if (!out.intensity.empty()) out.intensity[c] += in.intensity[i];
    if (!out.normals.empty() && in.normals[i].allFinite()) out.normals[c] += in.normals[i];
    if (count[c]++ == 0) {
      if (!out.semantic.empty()) out.semantic[c] = in.semantic[i];
      if (!out.instance.empty()) out.instance[c] = in.instance[i];
    }
  }
  if (!rgb_sum.empty()) out.rgb.resize(m);
  for (size_t c = 0; c < m; ++c) {
    const float inv = 1.0f / float(count[c]);
    out.xyz[c] *= inv;
    if (!rgb_sum.empty())
      for (int j = 0; j < 3; ++j) out.rgb[c][j] = uint8_t(std::lround(rgb_sum[c][j] * inv));
    if (!out.intensity.empty()) out.intensity[c] *= inv;
    if (!out.normals.empty()) {
      const float n = out.normals[c].norm();
      out.normals[c] = n > 0 ? Eigen::Vector3f(out.normals[c] / n) : Eigen::Vector3f::Zero();
    }
  }
  return out;
}

PointCloud subset(const PointCloud& in, const std::vector<uint32_t>& keep) {
  PointCloud out;
  out.reserve(keep.size());
  for (uint32_t i : keep) out.push_back_from(in, i);
  return out;
}

// Points whose 3x3x3 block of cells holds fewer than `min_count` points (themselves included).
std::vector<uint8_t> isolated_points(const std::vector<Eigen::Vector3f>& xyz, float cell, int min_count) {
  std::vector<uint32_t> all(xyz.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = uint32_t(i);
  CellBuckets b;
  b.build(xyz, all, cell);
  std::vector<uint8_t> sparse_cell(b.cells.size(), 0);
  for (size_t c = 0; c < b.cells.size(); ++c) {
    const Cell cc = b.cells[c];
    uint32_t n = 0;
    for (int dx = -1; dx <= 1 && n < uint32_t(min_count); ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const int32_t id = b.map.find(cell_key(cc.x + dx, cc.y + dy, cc.z + dz));
          if (id >= 0) n += b.start[id + 1] - b.start[id];
        }
    sparse_cell[c] = n < uint32_t(min_count);
  }
  std::vector<uint8_t> out(xyz.size());
  for (size_t i = 0; i < xyz.size(); ++i) out[i] = sparse_cell[b.cell_of_point[i]];
  return out;
}

// A value at quantile q of v (v is reordered).
float quantile(std::vector<float>& v, double q) {
  const size_t k = std::min(v.size() - 1, size_t(q * double(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

// The rotation taking `from` onto +z with the least turn (keeps the map's heading).
Eigen::Matrix3d rotation_to_z(const Eigen::Vector3d& from) {
  return Eigen::Quaterniond::FromTwoVectors(from.normalized(), Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

struct Floor {
  Eigen::Isometry3d floor_from_map = Eigen::Isometry3d::Identity();
  bool found = false;
};

Floor find_floor(const std::vector<Eigen::Vector3f>& xyz, const PreprocessOptions& opt, const Eigen::Vector3d* gravity) {
  Floor f;
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  if (gravity && gravity->allFinite() && gravity->norm() > 1e-9) up = -gravity->normalized();
  const Eigen::Vector3f upf = up.cast<float>();
  if (xyz.empty()) {
    f.floor_from_map.linear() = rotation_to_z(up);
    return f;
  }
  std::vector<float> h(xyz.size());
  for (size_t i = 0; i < xyz.size(); ++i) h[i] = upf.dot(xyz[i]);
  std::vector<float> hs = h;
  const float lowest = quantile(hs, 0.01);

  // RANSAC on the lowest layer (strided to <= 20k points), then a least-squares refit on every
  // point near that plane, so that a tilted floor is found whole.
  std::vector<Eigen::Vector3f> band;
  for (size_t i = 0; i < xyz.size(); ++i)
    if (h[i] <= lowest + opt.floor_search_band_m) band.push_back(xyz[i]);
  if (band.size() > 20000) {
    const size_t stride = (band.size() + 19999) / 20000;
    size_t j = 0;
    for (size_t i = 0; i < band.size(); i += stride) band[j++] = band[i];
    band.resize(j);
  }
  const double tilt = opt.floor_max_tilt_deg * M_PI / 180.0;
  PlaneFit plane = fit_plane_near_axis(band, up, gravity ? std::min(tilt, 5 * M_PI / 180.0) : tilt, opt.floor_inlier_m);
  Eigen::Vector3d normal = up;
  double offset = -lowest;  // fallback: the lowest layer is the floor
  if (plane.found) {
    if (plane.normal.dot(up) < 0) {
      plane.normal = -plane.normal;
      plane.d = -plane.d;
    }
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
    size_t n = 0;
    // The refit takes a wider band than RANSAC's: reconstructed floors are warped by a few
    // centimetres, and the whole floor, not its flattest patch, should come out at z = 0.
    for (const auto& p : xyz) {
      const Eigen::Vector3d q = p.cast<double>();
      if (std::abs(plane.normal.dot(q) + plane.d) > 3 * opt.floor_inlier_m) continue;
      sum += q;
      outer += q * q.transpose();
      ++n;
    }
    if (n >= 3 && double(n) >= opt.floor_min_share * double(xyz.size())) {
      const Eigen::Vector3d c = sum / double(n);
      const Eigen::Matrix3d cov = outer / double(n) - c * c.transpose();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
      Eigen::Vector3d nn = es.eigenvectors().col(0);
      if (nn.dot(up) < 0) nn = -nn;
      f.found = true;
      normal = gravity ? up : nn;  // with an IMU, gravity decides "up"; the plane the height
      offset = -normal.dot(c);
    }
  }
  if (!f.found) log::warn("perception: no floor plane found; levelled by the %s, floor = lowest layer", gravity ? "gravity vector" : "map's z axis");
  const Eigen::Matrix3d R = rotation_to_z(normal);
  f.floor_from_map.linear() = R;
  // Height along `normal` is invariant under R: z' = normal.p + offset.
  f.floor_from_map.translation() = Eigen::Vector3d(0, 0, offset);
  return f;
}

}  // namespace

PreprocessOptions preprocess_options(const Config::Perception& config) {
  PreprocessOptions o;
  o.max_points = config.max_points;
  o.voxel_m = config.voxel_m;
  return o;
}

Preprocessed preprocess(const PointCloud& map, const PreprocessOptions& opt, const Eigen::Vector3d* gravity) {
  map.validate();
  if (opt.max_points < 1) fail("perception: max_points must be positive (got %d)", opt.max_points);
  if (!(opt.voxel_m > 0)) fail("perception: voxel_m must be positive (got %g)", opt.voxel_m);
  Preprocessed out;
  out.cloud_index_of_map_point.assign(map.size(), -1);

  std::vector<uint32_t> valid;
  valid.reserve(map.size());
  for (size_t i = 0; i < map.size(); ++i)
    if (usable(map.xyz[i])) valid.push_back(uint32_t(i));
  if (valid.size() < map.size()) log::info("perception: dropped %zu non-finite or absurd points", map.size() - valid.size());

  // 1. Even downsampling, only when there are too many points: the grid grows (area scales
  //    with the square of the cell) until at most max_points cells are occupied.
  PointCloud cloud;
  std::vector<int32_t> rep(map.size(), -1);
  if (valid.size() > size_t(opt.max_points)) {
    double cell = opt.voxel_m;
    for (int attempt = 0;; ++attempt) {
      cloud = voxel_downsample(map, valid, float(cell), rep);
      if (cloud.size() <= size_t(opt.max_points)) break;
      if (attempt >= 20) fail("perception: could not downsample %zu points to %d", valid.size(), opt.max_points);
      cell *= std::sqrt(double(cloud.size()) / opt.max_points) * 1.02;
    }
    log::info("perception: %zu points downsampled to %zu (%.3f m grid)", valid.size(), cloud.size(), cell);
  } else {
    cloud = subset(map, valid);
    for (size_t k = 0; k < valid.size(); ++k) rep[valid[k]] = int32_t(k);
  }

  // 2. Isolated points (flying pixels, stray returns) out.
  const std::vector<uint8_t> isolated = isolated_points(cloud.xyz, float(opt.outlier_cell_m), opt.outlier_min_neighbours);
  std::vector<uint32_t> keep;
  std::vector<int32_t> new_index(cloud.size(), -1);
  for (size_t i = 0; i < cloud.size(); ++i)
    if (!isolated[i]) {
      new_index[i] = int32_t(keep.size());
      keep.push_back(uint32_t(i));
    }
  if (keep.size() < cloud.size()) {
    cloud = subset(cloud, keep);
  }
  for (size_t i = 0; i < map.size(); ++i)
    out.cloud_index_of_map_point[i] = rep[i] >= 0 ? new_index[size_t(rep[i])] : -1;

  // 3. Floor and levelling.
  const Floor floor = find_floor(cloud.xyz, opt, gravity);
  out.floor_from_map = floor.floor_from_map;
  out.floor_found = floor.found;
  const Eigen::Matrix3f R = floor.floor_from_map.linear().cast<float>();
  const Eigen::Vector3f t = floor.floor_from_map.translation().cast<float>();
  for (auto& p : cloud.xyz) p = R * p + t;
  for (auto& n : cloud.normals) n = R * n;
  out.cloud = std::move(cloud);
  return out;
}

}  // namespace hida::perception
