// The simulated L515: one ray per pixel through the room's BVH, then the faults a real L515
// shows (Intel's datasheet and user reports, design/sensor.md §2.5, §8): range-dependent noise,
// no return at grazing incidence or when too little light comes back (dark, distant, specular
// surfaces), flying pixels between foreground and background at depth edges, and sunlight
// washing out the returns in sunlit patches near windows.
#include <numbers>
#include <algorithm>
#include <cmath>
#include <limits>

#include "hida/core/error.hpp"
#include "sim/geometry.hpp"
#include "sim/random.hpp"

namespace hida::sim {

CameraIntrinsics l515_intrinsics(int width, int height) {
  // A unit's VGA calibration (square pixels, principal point a little off-centre, no
  // distortion reported — LRS gives depth the model NONE), scaled for XGA.
  CameraIntrinsics k;
  k.width = 640;
  k.height = 480;
  k.fx = k.fy = 458.3;
  k.cx = 322.6;
  k.cy = 243.4;
  if (width == 640 && height == 480) return k;
  if (width == 1024 && height == 768) return k.scaled(1.6);
  fail("unsupported L515 depth resolution %dx%d (the L515 streams 640x480 or 1024x768)", width,
       height);
}

// Datasheet precision: <= 2.5 mm at 1 m, <= 15.5 mm at 9 m (one sigma), linear in between.
double l515_noise_sigma(double depth_m) { return 0.000875 + 0.001625 * depth_m; }

namespace {

constexpr float kNoHit = std::numeric_limits<float>::infinity();
// Returned-signal threshold: rho / r^2 at which the L515 still ranges (95 % at 9 m and 15 % at
// 3.9 m both give ~0.011: the datasheet's range figures follow an inverse-square law).
constexpr float kSignalThreshold = 0.011f;

// Per-pixel random numbers that depend only on (key, pixel, draw).
struct PixelRandom {
  uint64_t key;
  uint64_t bits(int draw) const { return splitmix64(key + uint64_t(draw) * 0x632be59bd9b4e019ull); }
  float uniform(int draw) const { return float(bits(draw) >> 40) * 0x1.0p-24f; }
  // Zero mean, unit variance, bell-shaped: the sum of four 16-bit uniforms (Irwin–Hall), one
  // hash per draw instead of Box–Muller's log and cos — rendering draws several per pixel.
  float normal(int draw) const {
    const uint64_t b = bits(draw);
    const float sum = float((b & 0xffff) + ((b >> 16) & 0xffff) + ((b >> 32) & 0xffff) + (b >> 48));
    return (sum * (1.0f / 65536.0f) - 2.0f) * 1.7320508f;
  }
};

struct SunWindow {
  Eigen::Vector3f center, inward, along;  // pane centre, room-facing normal, horizontal axis
  float half_w, half_h;
  Eigen::Vector3f to_room;  // direction sunlight travels
};

}  // namespace

struct Renderer::Impl {
  std::vector<Primitive> primitives;
  Bvh bvh;
  CameraIntrinsics k;
  std::vector<Eigen::Vector3f> rays;  // camera frame, z = 1, so the hit distance is the depth
  Eigen::Vector3f lamp;
  std::vector<SunWindow> sun;
  std::array<float, 3> white_balance;

  Impl(const Room& room, const CameraIntrinsics& intrinsics)
      : primitives(room.primitives),
        bvh(room.primitives),
        k(intrinsics),
        white_balance(room.white_balance) {
    rays.resize(size_t(k.width) * k.height);
    for (int v = 0; v < k.height; ++v)
      for (int u = 0; u < k.width; ++u)
        rays[size_t(v) * k.width + u] = k.back_project(u, v, 1.0).cast<float>();
    Eigen::Vector2d c = Eigen::Vector2d::Zero();
    for (const auto& p : room.footprint) c += p;
    if (!room.footprint.empty()) c /= double(room.footprint.size());
    lamp = Eigen::Vector3f(float(c.x()), float(c.y()), float(room.ceiling_height - 0.3));
    for (int id : room.sunlit_windows) {
      const RoomObject* w = room.object(id);
      if (!w) continue;
      SunWindow s;
      s.center = w->center.cast<float>();
      s.inward = Eigen::Vector3f(float(std::cos(w->yaw)), float(std::sin(w->yaw)), 0);
      s.along = Eigen::Vector3f(-s.inward.y(), s.inward.x(), 0);
      s.half_w = float(w->half_extents.y());
      s.half_h = float(w->half_extents.z());
      // Sun elevation 30–50 degrees, azimuth within 35 degrees of the window normal.
      const double r1 = to_unit(splitmix64(uint64_t(id) * 7919u)),
                   r2 = to_unit(splitmix64(uint64_t(id) * 104729u));
      const float elev = float((30 + 20 * r1) * std::numbers::pi / 180),
                  az = float((r2 - 0.5) * 70 * std::numbers::pi / 180);
      s.to_room = (std::cos(elev) * (std::cos(az) * s.inward + std::sin(az) * s.along) -
                   std::sin(elev) * Eigen::Vector3f::UnitZ())
                      .normalized();
      sun.push_back(s);
    }
  }

  // Sunlight reaching `p` (surface normal n): the sun window it comes through, or -1.
  int sunlit(const Eigen::Vector3f& p, const Eigen::Vector3f& n) const {
    for (size_t i = 0; i < sun.size(); ++i) {
      const SunWindow& s = sun[i];
      if (n.dot(s.to_room) >= 0) continue;  // facing away from the sun
      const float denom = -s.to_room.dot(s.inward);
      const float t = (p - s.center).dot(s.inward) / denom;  // back along the sunbeam to the pane
      if (!(t > 0.05f)) continue;
      const Eigen::Vector3f q = p - s.to_room * t - s.center;
      if (std::abs(q.dot(s.along)) > s.half_w || std::abs(q.z()) > s.half_h) continue;
      if (bvh.occluded(p + n * 0.005f, -s.to_room, 0.0f, t - 0.08f)) continue;
      return int(i);
    }
    return -1;
  }
};

Renderer::Renderer(const Room& room, const CameraIntrinsics& intrinsics)
    : impl_(new Impl(room, intrinsics)) {
  if (!intrinsics.valid())
    fail("renderer: invalid intrinsics %dx%d", intrinsics.width, intrinsics.height);
}

Renderer::~Renderer() { delete impl_; }

double Renderer::cast(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                      int* instance_id) const {
  RayHit hit;
  if (!impl_->bvh.intersect(origin.cast<float>(), dir.cast<float>(), 0.0f, 1e3f, hit)) return -1;
  if (instance_id) *instance_id = impl_->primitives[hit.primitive].instance_id;
  return hit.t;
}

void Renderer::render(const Eigen::Isometry3d& world_from_camera, bool noise, uint64_t noise_key,
                      DepthFrame& frame, std::vector<uint16_t>& instance) const {
  const Impl& m = *impl_;
  const int W = m.k.width, H = m.k.height;
  const size_t n = size_t(W) * H;
  frame.resize(W, H, true);
  frame.intrinsics = m.k;
  frame.depth_unit = kL515DepthUnit;
  instance.assign(n, 0);
  thread_local std::vector<float> exact, measured;
  exact.assign(n, kNoHit);
  measured.assign(n, 0.0f);

  const Eigen::Matrix3f R = world_from_camera.rotation().cast<float>();
  const Eigen::Vector3f o = world_from_camera.translation().cast<float>();
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f d = R * m.rays[i];
    RayHit hit;
    uint8_t* rgb = &frame.rgb[3 * i];
    if (!m.bvh.intersect(o, d, 0.0f, 30.0f, hit)) {
      rgb[0] = rgb[1] = rgb[2] = 0;
      continue;
    }
    const Primitive& prim = m.primitives[hit.primitive];
    instance[i] = uint16_t(prim.instance_id);
    exact[i] = hit.t;
    const Eigen::Vector3f p = o + d * hit.t;
    const float len = d.norm(), range = hit.t * len;
    const float cos_inc = std::abs(hit.normal.dot(d)) / len;
    const PixelRandom rnd{mix(noise_key, i)};

    // Colour: albedo with a faint cell texture, a ceiling lamp, ambient light, sun patches.
    const int sun = m.sunlit(p, hit.normal);
    {
      const Eigen::Vector3f to_lamp = m.lamp - p;
      const float dl = to_lamp.norm();
      const float lambert = std::max(0.0f, hit.normal.dot(to_lamp) / dl) / (1.0f + 0.04f * dl * dl);
      float shade = 0.35f + 0.75f * lambert;
      if (sun >= 0) shade += 0.9f * std::max(0.0f, -hit.normal.dot(m.sun[size_t(sun)].to_room));
      const uint64_t cell = mix(
          uint64_t(int64_t(std::floor(p.x() * 10)) + 100000),
          uint64_t(int64_t(std::floor(p.y() * 10)) + 100000),
          uint64_t(int64_t(std::floor(p.z() * 10)) + 100000) ^ (uint64_t(prim.instance_id) << 40));
      shade *= 0.95f + 0.1f * float(to_unit(cell));
      for (int c = 0; c < 3; ++c) {
        float v = prim.albedo[size_t(c)] * shade * m.white_balance[size_t(c)];
        if (noise) v += 2.0f * rnd.normal(10 + c);
        rgb[c] = uint8_t(std::clamp(v + 0.5f, 0.0f, 255.0f));
      }
    }

    if (!noise) {
      measured[i] = hit.t;
      continue;
    }
    // Depth: does enough light come back, and how noisy is it?
    if (cos_inc < 0.06f) continue;  // grazing
    if (cos_inc < 0.16f && rnd.uniform(0) < (0.16f - cos_inc) / 0.1f) continue;
    if (prim.specular && !(cos_inc > 0.97f && rnd.uniform(1) < 0.7f))
      continue;  // mirror-like: only head-on
    const float q = prim.ir_reflectivity * cos_inc / (range * range) / kSignalThreshold;
    if (q < 1.25f && rnd.uniform(2) < (1.25f - q) / 0.5f) continue;  // too little light back
    float sigma = float(l515_noise_sigma(hit.t)) * std::max(1.0f, 1.0f / std::sqrt(q));
    if (sun >= 0) {
      if (rnd.uniform(3) < 0.55f) continue;  // ambient IR swamps the receiver
      sigma *= 3;
    }
    measured[i] = hit.t + sigma * rnd.normal(4);
  }

  // Flying pixels: the laser spot straddles a depth edge and the L515 reports a depth between
  // the two surfaces.
  if (noise) {
    for (int v = 1; v + 1 < H; ++v)
      for (int u = 1; u + 1 < W; ++u) {
        const size_t i = size_t(v) * W + u;
        if (measured[i] <= 0) continue;
        const float z = exact[i];
        float far = z;
        for (size_t j : {i - 1, i + 1, i - W, i + W})
          if (exact[j] != kNoHit && exact[j] > far) far = exact[j];
        if (far - z < 0.05f + 0.03f * z) continue;
        const PixelRandom rnd{mix(noise_key ^ 0xf1f1f1f1ull, i)};
        if (rnd.uniform(0) < 0.35f) measured[i] = z + rnd.uniform(1) * 0.9f * (far - z);
      }
  }

  for (size_t i = 0; i < n; ++i) {
    const float z = measured[i];
    frame.depth[i] = (z >= float(kL515MinRange) && z <= float(kL515MaxRange))
                         ? uint16_t(z * (1.0f / kL515DepthUnit) + 0.5f)
                         : 0;
  }
}

}  // namespace hida::sim
