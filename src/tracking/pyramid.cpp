#include "pyramid.hpp"

#include <cmath>
#include <limits>
#include <Eigen/Geometry>

namespace hida::tracking {

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

bool same_lens(const CameraIntrinsics& a, const CameraIntrinsics& b) {
  return a.width == b.width && a.height == b.height && a.fx == b.fx && a.fy == b.fy &&
         a.cx == b.cx && a.cy == b.cy && a.distortion == b.distortion && a.coeffs == b.coeffs;
}

// Half resolution: per 2x2 block, the mean of the depths within a few percent of the nearest
// one, so a block straddling an edge takes the front surface instead of a point in mid-air.
std::vector<float> halve(const std::vector<float>& depth, int w, int h) {
  const int hw = w / 2, hh = h / 2;
  std::vector<float> out(size_t(hw) * hh, kNaN);
  for (int v = 0; v < hh; ++v)
    for (int u = 0; u < hw; ++u) {
      const float* r0 = &depth[size_t(2 * v) * w + 2 * u];
      const float block[4] = {r0[0], r0[1], r0[w], r0[w + 1]};
      float nearest = std::numeric_limits<float>::infinity();
      for (float d : block)
        if (d < nearest) nearest = d;  // NaN compares false
      if (!std::isfinite(nearest)) continue;
      float sum = 0;
      int n = 0;
      for (float d : block)
        if (d <= nearest * 1.03f) sum += d, ++n;
      out[size_t(v) * hw + u] = sum / float(n);
    }
  return out;
}

// Points by back-projection.
void fill_points(PyramidLevel& l, const std::vector<float>& depth) {
  const int w = l.width, h = l.height;
  l.points.assign(size_t(w) * h, Eigen::Vector3f::Constant(kNaN));
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const float d = depth[size_t(v) * w + u];
      if (d > 0) l.points[size_t(v) * w + u] = {(u - l.cx) / l.fx * d, (v - l.cy) / l.fy * d, d};
    }
}

// Normals by central differences over `r` pixels on the organised image:
// n = (P(u+r,v) - P(u-r,v)) x (P(u,v+r) - P(u,v-r)), turned to face the camera. The baseline
// matters: at 3 m the L515's ~6 mm range noise equals the pixel pitch at 640x480, so one-pixel
// differences give random normals. Neighbours farther than `jump` (relative depth) from the
// centre mean an occlusion edge: no normal.
void fill_normals(PyramidLevel& l, const std::vector<float>& depth, int r, float jump) {
  const int w = l.width, h = l.height;
  l.normals.assign(size_t(w) * h, Eigen::Vector3f::Constant(kNaN));
  const size_t dv = size_t(r) * w;
  for (int v = r; v + r < h; ++v)
    for (int u = r; u + r < w; ++u) {
      const size_t i = size_t(v) * w + u;
      const float d = depth[i];
      if (!(d > 0)) continue;
      const float dl = depth[i - r], dr = depth[i + r], du = depth[i - dv], dd = depth[i + dv];
      const float tol = jump * d;
      // Written so that a NaN neighbour fails the test.
      if (!(std::abs(dl - d) < tol && std::abs(dr - d) < tol && std::abs(du - d) < tol &&
            std::abs(dd - d) < tol))
        continue;
      Eigen::Vector3f n =
          (l.points[i + r] - l.points[i - r]).cross(l.points[i + dv] - l.points[i - dv]);
      const float norm = n.norm();
      if (!(norm > 0)) continue;
      n /= norm;
      if (n.dot(l.points[i]) > 0) n = -n;
      l.normals[i] = n;
    }
}

// Level 0 takes the normal of its parent pixel at level 1 (averaged depth, wider baseline)
// where the two depths agree.
void normals_from_parent(PyramidLevel& fine, const PyramidLevel& coarse) {
  fine.normals.assign(fine.points.size(), Eigen::Vector3f::Constant(kNaN));
  for (int v = 0; v < fine.height; ++v)
    for (int u = 0; u < fine.width; ++u) {
      const int cu = std::min(u / 2, coarse.width - 1), cv = std::min(v / 2, coarse.height - 1);
      const size_t i = size_t(v) * fine.width + u, j = size_t(cv) * coarse.width + cu;
      const float z = fine.points[i].z(), zc = coarse.points[j].z();
      if (std::abs(z - zc) < 0.03f * z) fine.normals[i] = coarse.normals[j];  // NaN fails
    }
}

}  // namespace

size_t Pyramid::memory_bytes() const {
  size_t b = rgb.size() * 3;
  for (const auto& l : levels) b += (l.points.size() + l.normals.size()) * sizeof(Eigen::Vector3f);
  return b;
}

Pyramid PyramidBuilder::build(const DepthFrame& frame, int levels) {
  Pyramid pyr;
  const int w = frame.width, h = frame.height;
  const CameraIntrinsics& k = frame.intrinsics;
  if (w <= 0 || h <= 0 || frame.depth.size() != size_t(w) * h || !k.valid() || k.width != w ||
      k.height != h || !std::isfinite(k.fx + k.fy + k.cx + k.cy))
    return pyr;  // unusable frame: no levels, no valid points
  const bool distorted = k.distortion != CameraIntrinsics::Distortion::none;
  if (distorted && !same_lens(k, remap_for_)) {
    // For each pixel of the undistorted pinhole image, the source pixel its ray falls on.
    remap_.assign(size_t(w) * h, -1);
    for (int v = 0; v < h; ++v)
      for (int u = 0; u < w; ++u) {
        const Eigen::Vector2d s = k.project({(u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0});
        const long su = std::lround(s.x()), sv = std::lround(s.y());
        if (su >= 0 && su < w && sv >= 0 && sv < h)
          remap_[size_t(v) * w + u] = int32_t(sv * w + su);
      }
    remap_for_ = k;
  }
  auto source_pixel = [&](size_t i) -> long { return distorted ? remap_[i] : long(i); };

  // Level 0 depth in metres; NaN where there is no usable return.
  std::vector<float> depth(size_t(w) * h, kNaN);
  const double unit = frame.depth_unit;
  if (unit > 0 && std::isfinite(unit))
    for (size_t i = 0; i < depth.size(); ++i) {
      const long s = source_pixel(i);
      if (s < 0) continue;
      const double d = frame.depth[size_t(s)] * unit;
      if (d >= min_m_ && d <= max_m_) depth[i] = float(d);
    }
  if (frame.has_rgb() && frame.rgb.size() == size_t(w) * h * 3) {
    pyr.rgb.assign(size_t(w) * h, {0, 0, 0});
    for (size_t i = 0; i < pyr.rgb.size(); ++i) {
      const long s = source_pixel(i);
      if (s >= 0)
        pyr.rgb[i] = {frame.rgb[size_t(s) * 3], frame.rgb[size_t(s) * 3 + 1],
                      frame.rgb[size_t(s) * 3 + 2]};
    }
  }

  PyramidLevel l;
  l.width = w, l.height = h;
  l.fx = float(k.fx), l.fy = float(k.fy), l.cx = float(k.cx), l.cy = float(k.cy);
  std::vector<float> level_depth = std::move(depth);
  for (int level = 0; level < levels && l.width >= 8 && l.height >= 8; ++level) {
    if (level > 0) {
      level_depth = halve(level_depth, l.width, l.height);
      l.width /= 2, l.height /= 2;
      l.fx *= 0.5f, l.fy *= 0.5f;
      l.cx = (l.cx + 0.5f) * 0.5f - 0.5f;  // pixel centres: u' + 0.5 = (u + 0.5) / 2
      l.cy = (l.cy + 0.5f) * 0.5f - 0.5f;
    }
    fill_points(l, level_depth);
    const int baseline = level == 1 ? 2 : 1;
    if (level > 0 || levels == 1)
      fill_normals(l, level_depth, baseline, 0.03f * float(baseline << level));
    pyr.levels.push_back(std::move(l));
    const PyramidLevel& last = pyr.levels.back();
    l = PyramidLevel{last.width, last.height, last.fx, last.fy, last.cx, last.cy, {}, {}};
  }
  if (pyr.levels.size() > 1) normals_from_parent(pyr.levels[0], pyr.levels[1]);
  if (!pyr.levels.empty()) {
    const PyramidLevel& l0 = pyr.levels[0];
    for (size_t i = 0; i < l0.points.size(); ++i) pyr.valid_points += l0.valid(i);
  }
  return pyr;
}

}  // namespace hida::tracking
