// Pre-processing: drop non-finite points, downsample evenly (voxel grid, only above
// max_points), remove isolated points (neighbour count on a voxel hash), find the floor and
// level the cloud so that z is up and the floor is z = 0.
#include <numbers>
#include <algorithm>
#include <chrono>
#include <cmath>

#include <Eigen/Eigenvalues>

#include "hida/core/error.hpp"
#include "hida/core/log.hpp"
#include "hida/core/voxel_hash.hpp"
#include "hida/perception/perception.hpp"
#include "pcl_stages.hpp"

namespace hida::perception {
namespace {

// Farther than this from the origin is a corrupt coordinate, not a room.
constexpr float kMaxCoordinate = 1.0e5f;

bool usable(const Eigen::Vector3f& p) {
  return p.allFinite() && p.cwiseAbs().maxCoeff() < kMaxCoordinate;
}

// Sums of the points that fell into one cell.
struct CellSums {
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero();
  Eigen::Vector3f rgb = Eigen::Vector3f::Zero(), normal = Eigen::Vector3f::Zero();
  float intensity = 0;
  uint32_t count = 0;
  uint32_t first = 0;  // input index of the first point: its labels stand for the cell
  void add(const CellSums& o) {
    xyz += o.xyz;
    rgb += o.rgb;
    normal += o.normal;
    intensity += o.intensity;
    count += o.count;
  }
};

// Cell id per point (ids dense from 0; `cells` gets their number). One hash table over a
// million cells misses the cache on nearly every insert, so points are first counting-sorted
// into blocks of 32^3 cells (a few thousand blocks: that table stays in cache), then each
// block's cells are numbered with a table of the block's size. Ids come out block by block,
// so cells that are near in space are near in memory for the passes that follow.
std::vector<int32_t> assign_cells(const std::vector<Eigen::Vector3f>& pts, float cell,
                                  size_t& cells) {
  const float inv = 1.0f / cell;
  constexpr int kBlockShift = 5;
  std::vector<Cell> cell_of(pts.size());
  std::vector<int32_t> block_of(pts.size());
  CellMap blocks(1024);
  std::vector<uint32_t> block_start;
  for (size_t k = 0; k < pts.size(); ++k) {
    const Cell c = hida::cell_of(pts[k], inv);
    cell_of[k] = c;
    const int32_t b =
        blocks.find_or_insert(cell_key(c.x >> kBlockShift, c.y >> kBlockShift, c.z >> kBlockShift));
    if (size_t(b) == block_start.size()) block_start.push_back(0);
    block_of[k] = b;
    ++block_start[size_t(b)];
  }
  uint32_t acc = 0;
  for (uint32_t& n : block_start) {
    const uint32_t c = n;
    n = acc;
    acc += c;
  }
  block_start.push_back(acc);
  std::vector<uint32_t> order(pts.size());
  {
    std::vector<uint32_t> fill(block_start.begin(), block_start.end() - 1);
    for (size_t k = 0; k < pts.size(); ++k) order[fill[size_t(block_of[k])]++] = uint32_t(k);
  }
  std::vector<int32_t> id(pts.size());
  int32_t next = 0;
  for (size_t b = 0; b + 1 < block_start.size(); ++b) {
    CellMap local(block_start[b + 1] - block_start[b]);
    for (uint32_t o = block_start[b]; o < block_start[b + 1]; ++o) {
      const uint32_t k = order[o];
      const Cell c = cell_of[k];
      const int32_t l = local.find_or_insert(cell_key(c.x, c.y, c.z));
      id[k] = next + l;
    }
    next += int32_t(local.size());
  }
  cells = size_t(next);
  return id;
}

// Even downsampling: one point per occupied cell of the smallest grid (from voxel_m up) that
// leaves at most max_points cells, at the mean of the cell's points (colour, intensity, normal
// averaged; labels of its first point). The points are binned once at voxel_m; coarser grids
// bin those cells' centroids (hundreds of thousands, not millions). `rep`: input index -> cell.
PointCloud voxel_downsample(const PointCloud& in, const std::vector<uint32_t>& idx, double voxel_m,
                            size_t max_points, std::vector<int32_t>& rep) {
  std::vector<Eigen::Vector3f> pts(idx.size());
  for (size_t k = 0; k < idx.size(); ++k) pts[k] = in.xyz[idx[k]];
  size_t m = 0;
  std::vector<int32_t> cell_of_point = assign_cells(pts, float(voxel_m), m);
  std::vector<CellSums> sums(m);
  for (size_t k = 0; k < idx.size(); ++k) {
    const uint32_t i = idx[k];
    CellSums& s = sums[size_t(cell_of_point[k])];
    if (s.count == 0) s.first = i;
    ++s.count;
    s.xyz += in.xyz[i].cast<double>();
    if (in.has_rgb()) s.rgb += Eigen::Vector3f(in.rgb[i][0], in.rgb[i][1], in.rgb[i][2]);
    if (!in.intensity.empty()) s.intensity += in.intensity[i];
    if (!in.normals.empty() && in.normals[i].allFinite()) s.normal += in.normals[i];
  }
  double cell = voxel_m;
  for (int attempt = 0; sums.size() > max_points; ++attempt) {
    if (attempt >= 30)
      fail("perception: could not downsample %zu points to %zu", idx.size(), max_points);
    cell *=
        std::sqrt(double(sums.size()) / double(max_points)) * 1.02;  // occupied area ~ 1 / cell^2
    std::vector<Eigen::Vector3f> centroids(sums.size());
    for (size_t c = 0; c < sums.size(); ++c)
      centroids[c] = (sums[c].xyz / double(sums[c].count)).cast<float>();
    size_t coarse_n = 0;
    const std::vector<int32_t> coarse = assign_cells(centroids, float(cell), coarse_n);
    std::vector<CellSums> merged(coarse_n);
    for (size_t c = 0; c < sums.size(); ++c) {
      CellSums& t = merged[size_t(coarse[c])];
      if (t.count == 0) t.first = sums[c].first;
      t.add(sums[c]);
    }
    for (int32_t& c : cell_of_point) c = coarse[size_t(c)];
    sums = std::move(merged);
  }
  for (size_t k = 0; k < idx.size(); ++k) rep[idx[k]] = cell_of_point[k];
  log::info("perception: %zu points downsampled to %zu (%.3f m grid)", idx.size(), sums.size(),
            cell);

  PointCloud out;
  m = sums.size();
  out.xyz.resize(m);
  if (in.has_rgb()) out.rgb.resize(m);
  if (!in.intensity.empty()) out.intensity.resize(m);
  if (!in.normals.empty()) out.normals.resize(m);
  if (!in.semantic.empty()) out.semantic.resize(m);
  if (!in.instance.empty()) out.instance.resize(m);
  for (size_t c = 0; c < m; ++c) {
    const CellSums& s = sums[c];
    const float inv = 1.0f / float(s.count);
    out.xyz[c] = (s.xyz / double(s.count)).cast<float>();
    if (!out.rgb.empty())
      for (int j = 0; j < 3; ++j) out.rgb[c][j] = uint8_t(std::lround(s.rgb[j] * inv));
    if (!out.intensity.empty()) out.intensity[c] = s.intensity * inv;
    if (!out.normals.empty()) {
      const float n = s.normal.norm();
      out.normals[c] = n > 0 ? Eigen::Vector3f(s.normal / n) : Eigen::Vector3f::Zero();
    }
    if (!out.semantic.empty()) out.semantic[c] = in.semantic[s.first];
    if (!out.instance.empty()) out.instance[c] = in.instance[s.first];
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
std::vector<uint8_t> isolated_points(const std::vector<Eigen::Vector3f>& xyz, float cell,
                                     int min_count) {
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
  return Eigen::Quaterniond::FromTwoVectors(from.normalized(), Eigen::Vector3d::UnitZ())
      .toRotationMatrix();
}

struct Floor {
  Eigen::Isometry3d floor_from_map = Eigen::Isometry3d::Identity();
  bool found = false;
};

Floor find_floor(const std::vector<Eigen::Vector3f>& xyz, const PreprocessOptions& opt,
                 const Eigen::Vector3d* gravity) {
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
  const double tilt = opt.floor_max_tilt_deg * std::numbers::pi / 180.0;
  PlaneFit plane = fit_plane_near_axis(
      band, up, gravity ? std::min(tilt, 5 * std::numbers::pi / 180.0) : tilt, opt.floor_inlier_m);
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
  if (!f.found)
    log::warn("perception: no floor plane found; levelled by the %s, floor = lowest layer",
              gravity ? "gravity vector" : "map's z axis");
  const Eigen::Matrix3d R = rotation_to_z(normal);
  f.floor_from_map.linear() = R;
  // Height along `normal` is invariant under R: z' = normal.p + offset.
  f.floor_from_map.translation() = Eigen::Vector3d(0, 0, offset);
  return f;
}

}  // namespace

settings::Section settings_section(Settings& s) {
  using namespace settings;
  return {"perception",
          {{"model", s.model, Choices{}},
           {"max_points", s.preprocess.max_points, IntRange{1000, 5000000}},
           {"voxel_m", s.preprocess.voxel_m, RealRange{0.005, 0.2}},
           {"threads", s.threads, IntRange{0, kMaxThreads}}}};
}

Preprocessed preprocess(const PointCloud& map, const PreprocessOptions& opt,
                        const Eigen::Vector3d* gravity) {
  map.validate();
  if (opt.max_points < 1) fail("perception: max_points must be positive (got %d)", opt.max_points);
  if (!(opt.voxel_m > 0)) fail("perception: voxel_m must be positive (got %g)", opt.voxel_m);
  Preprocessed out;
  out.cloud_index_of_map_point.assign(map.size(), -1);
  const auto t0 = std::chrono::steady_clock::now();
  auto ms_since = [](std::chrono::steady_clock::time_point t) {
    return 1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  };

  std::vector<uint32_t> valid;
  valid.reserve(map.size());
  for (size_t i = 0; i < map.size(); ++i)
    if (usable(map.xyz[i])) valid.push_back(uint32_t(i));
  if (valid.size() < map.size())
    log::info("perception: dropped %zu non-finite or absurd points", map.size() - valid.size());

  // 1. Even downsampling, only when there are too many points: the grid grows (area scales
  //    with the square of the cell) until at most max_points cells are occupied.
  PointCloud cloud;
  std::vector<int32_t> rep(map.size(), -1);
  if (valid.size() > size_t(opt.max_points)) {
    cloud = voxel_downsample(map, valid, opt.voxel_m, size_t(opt.max_points), rep);
  } else {
    cloud = subset(map, valid);
    for (size_t k = 0; k < valid.size(); ++k) rep[valid[k]] = int32_t(k);
  }

  const double downsample_ms = ms_since(t0);
  const auto t1 = std::chrono::steady_clock::now();

  // 2. Isolated points (flying pixels, stray returns) out.
  const std::vector<uint8_t> isolated =
      isolated_points(cloud.xyz, float(opt.outlier_cell_m), opt.outlier_min_neighbours);
  std::vector<uint32_t> keep;
  std::vector<int32_t> new_index(cloud.size(), -1);
  for (size_t i = 0; i < cloud.size(); ++i)
    if (!isolated[i]) {
      new_index[i] = int32_t(keep.size());
      keep.push_back(uint32_t(i));
    }
  if (keep.size() < cloud.size()) { cloud = subset(cloud, keep); }
  for (size_t i = 0; i < map.size(); ++i)
    out.cloud_index_of_map_point[i] = rep[i] >= 0 ? new_index[size_t(rep[i])] : -1;

  const double outlier_ms = ms_since(t1);
  const auto t2 = std::chrono::steady_clock::now();

  // 3. Floor and levelling.
  const Floor floor = find_floor(cloud.xyz, opt, gravity);
  out.floor_from_map = floor.floor_from_map;
  out.floor_found = floor.found;
  const Eigen::Matrix3f R = floor.floor_from_map.linear().cast<float>();
  const Eigen::Vector3f t = floor.floor_from_map.translation().cast<float>();
  for (auto& p : cloud.xyz) p = R * p + t;
  for (auto& n : cloud.normals) n = R * n;
  log::debug(
      "perception: pre-processing %zu -> %zu points: downsample %.1f ms, outliers %.1f ms, floor + level %.1f ms",
      map.size(), cloud.size(), downsample_ms, outlier_ms, ms_since(t2));
  out.cloud = std::move(cloud);
  return out;
}

}  // namespace hida::perception
