// The wearer's motion and the IMU it produces. The body (belt) follows a smooth plan sampled at
// 600 Hz — the common multiple of 30 fps and the 200 Hz IMU — with the sway of a person standing
// or walking on top; the camera rides on the belt 15 cm ahead of the body's turning axis,
// pitched down so the floor ahead is in view. The IMU is the finite-difference derivative of
// that exact motion at the IMU's mounting point, plus bias and noise.
#include <numbers>
#include <algorithm>
#include <cmath>
#include <queue>

#include "hida/core/error.hpp"
#include "hida/sim/sim.hpp"
#include "sim/random.hpp"

namespace hida::sim {

namespace {

constexpr double kTickHz = 600;
constexpr double kImuHz = 200;
constexpr double kGravity = 9.80665;
// LRS's default depth-to-IMU translation (identity rotation), design/sensor.md §5.
const Eigen::Vector3d kImuOffset(-0.01245, 0.01642, 0.00057);

struct BodyState {
  double x, y, yaw;
  double speed = 0;  // forward m/s (walking) or yaw rate magnitude scale, drives the gait
  double phase = 0;  // gait phase in steps
};

// Optical frame (+z forward, +x right, +y down) in the body frame (+x ahead, +y left, +z up).
Eigen::Matrix3d body_from_optical() {
  Eigen::Matrix3d m;
  m << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  return m;
}

// Raised-cosine bump of half-width w centred at c, and its integral from -inf.
double bump(double t, double c, double w) {
  const double s = (t - c) / w;
  return std::abs(s) >= 1 ? 0 : 0.5 * (1 + std::cos(std::numbers::pi * s));
}
double bump_integral(double t, double c, double w) {
  const double s = std::clamp((t - c) / w, -1.0, 1.0);
  return 0.5 * w * ((s + 1) + std::sin(std::numbers::pi * s) / std::numbers::pi);
}

// Turning on the spot: bursts of turning of irregular size and speed, with pauses between.
std::vector<BodyState> plan_spin(const Room& room, double duration, Rng& rng) {
  const double t0 = std::min(0.8, duration * 0.05), t1 = duration - std::min(0.6, duration * 0.04);
  const int bursts = rng.integer(4, 7);
  struct Burst {
    double c, w, a;
  };
  std::vector<Burst> bs;
  const double slot = (t1 - t0) / bursts;
  for (int i = 0; i < bursts; ++i) {
    const double w = slot * rng.uniform(0.3, 0.62);  // half-width: some overlap, some pause
    const double c =
        std::clamp(t0 + slot * (i + 0.5) + rng.uniform(-0.2, 0.2) * slot, t0 + w, t1 - w);
    bs.push_back({c, w, rng.uniform(0.4, 1.6)});
  }
  double total = 0;
  for (const Burst& b : bs) total += b.a * b.w;  // integral of a bump = a * w
  const double turn = 2 * std::numbers::pi * rng.uniform(1.0, 1.06) * (rng.chance(0.5) ? 1 : -1);
  for (Burst& b : bs) b.a *= turn / total;
  const Eigen::Vector3d start = room.doorway.translation();
  const double yaw0 = std::atan2(room.doorway.rotation()(1, 0), room.doorway.rotation()(0, 0));
  const double drift_a = rng.uniform(0.02, 0.05), drift_f = rng.uniform(0.05, 0.12),
               drift_p = rng.uniform(0, 2 * std::numbers::pi);
  double peak = 0;
  for (const Burst& b : bs) peak = std::max(peak, std::abs(b.a));
  const int n = int(std::ceil(duration * kTickHz)) + 2;
  std::vector<BodyState> out(static_cast<size_t>(n));
  double phase = 0;
  for (int i = 0; i < n; ++i) {
    const double t = i / kTickHz;
    double yaw = yaw0, rate = 0;
    for (const Burst& b : bs)
      yaw += b.a * bump_integral(t, b.c, b.w), rate += b.a * bump(t, b.c, b.w);
    phase += std::abs(rate) / (peak > 0 ? peak : 1) * 1.6 / kTickHz;  // little steps while turning
    // The turning axis wanders a few centimetres (people shuffle as they turn).
    const double dx = drift_a * std::sin(2 * std::numbers::pi * drift_f * t + drift_p),
                 dy = drift_a * 0.6 * std::sin(2 * std::numbers::pi * drift_f * 1.7 * t);
    out[size_t(i)] = {start.x() + dx, start.y() + dy, yaw, std::abs(rate) / (peak > 0 ? peak : 1),
                      phase};
  }
  return out;
}

// Free floor for a walking body of `radius` on a grid.
struct FreeGrid {
  double cell = 0.1;
  Eigen::Vector2d origin;
  int nx = 0, ny = 0;
  std::vector<uint8_t> free;
  bool ok(int x, int y) const {
    return x >= 0 && y >= 0 && x < nx && y < ny && free[size_t(y) * nx + x];
  }
  Eigen::Vector2d center(int x, int y) const {
    return origin + Eigen::Vector2d((x + 0.5) * cell, (y + 0.5) * cell);
  }
  std::pair<int, int> index(const Eigen::Vector2d& p) const {
    return {int(std::floor((p.x() - origin.x()) / cell)),
            int(std::floor((p.y() - origin.y()) / cell))};
  }
};

FreeGrid free_grid(const Room& room, double radius) {
  FreeGrid g;
  Eigen::AlignedBox2d b;
  for (const auto& p : room.footprint) b.extend(p);
  g.origin = b.min();
  g.nx = int(std::ceil(b.sizes().x() / g.cell));
  g.ny = int(std::ceil(b.sizes().y() / g.cell));
  g.free.assign(size_t(g.nx) * g.ny, 0);
  const auto& fp = room.footprint;
  for (int y = 0; y < g.ny; ++y)
    for (int x = 0; x < g.nx; ++x) {
      const Eigen::Vector2d p = g.center(x, y);
      if (!room.contains_xy(p)) continue;
      bool free = true;
      for (size_t i = 0; i < fp.size() && free; ++i) {
        const Eigen::Vector2d a = fp[i], c = fp[(i + 1) % fp.size()];
        const double t = std::clamp((p - a).dot(c - a) / (c - a).squaredNorm(), 0.0, 1.0);
        free = (a + t * (c - a) - p).norm() > radius;
      }
      for (const RoomObject& o : room.objects) {
        if (!free) break;
        if (o.nyu40_id == kNyuWall || o.nyu40_id == kNyuFloor || o.nyu40_id == kNyuCeiling)
          continue;
        if (o.center.z() - o.half_extents.z() > 1.9) continue;  // above the head
        const Eigen::Vector2d d = p - o.center.head<2>();
        const double c = std::cos(o.yaw), s = std::sin(o.yaw);
        const Eigen::Vector2d l(std::abs(c * d.x() + s * d.y()) - o.half_extents.x(),
                                std::abs(-s * d.x() + c * d.y()) - o.half_extents.y());
        free = l.cwiseMax(0.0).norm() > radius;
      }
      g.free[size_t(y) * g.nx + x] = free;
    }
  return g;
}

// Shortest 8-connected path between cells (Dijkstra); empty if unreachable.
std::vector<Eigen::Vector2d> grid_path(const FreeGrid& g, std::pair<int, int> from,
                                       std::pair<int, int> to,
                                       std::vector<double>* dist_out = nullptr) {
  const size_t n = g.free.size();
  std::vector<double> dist(n, 1e18);
  std::vector<int> prev(n, -1);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> open;
  const int s = from.second * g.nx + from.first;
  dist[size_t(s)] = 0;
  open.push({0, s});
  while (!open.empty()) {
    const auto [d, c] = open.top();
    open.pop();
    if (d > dist[size_t(c)]) continue;
    const int cx = c % g.nx, cy = c / g.nx;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        if ((!dx && !dy) || !g.ok(cx + dx, cy + dy)) continue;
        if (dx && dy && (!g.ok(cx + dx, cy) || !g.ok(cx, cy + dy))) continue;  // no corner cutting
        const int nc = (cy + dy) * g.nx + cx + dx;
        const double nd = d + ((dx && dy) ? 1.41421356 : 1.0);
        if (nd < dist[size_t(nc)]) dist[size_t(nc)] = nd, prev[size_t(nc)] = c, open.push({nd, nc});
      }
  }
  if (dist_out) *dist_out = dist;
  std::vector<Eigen::Vector2d> path;
  const int t = to.second * g.nx + to.first;
  if (to.first < 0 || dist[size_t(t)] >= 1e18) return path;
  for (int c = t; c >= 0; c = prev[size_t(c)]) path.push_back(g.center(c % g.nx, c / g.nx));
  std::reverse(path.begin(), path.end());
  return path;
}

// Walking through the room: to the far end, then to other free spots, pausing at each.
std::vector<BodyState> plan_walk(const Room& room, double duration, Rng& rng) {
  const FreeGrid g = free_grid(room, 0.36);
  const Eigen::Vector3d start = room.doorway.translation();
  double yaw = std::atan2(room.doorway.rotation()(1, 0), room.doorway.rotation()(0, 0));
  // Plan from the free cell nearest the doorway (the wearer may stand closer to the door leaf
  // than the body clearance the planner keeps).
  auto cell = g.index(start.head<2>());
  double nearest = 1e18;
  for (int y = 0; y < g.ny; ++y)
    for (int x = 0; x < g.nx; ++x)
      if (g.ok(x, y) && (g.center(x, y) - start.head<2>()).squaredNorm() < nearest)
        nearest = (g.center(x, y) - start.head<2>()).squaredNorm(), cell = {x, y};
  if (nearest > 1.0) fail("sim walk: no free floor within 1 m of the doorway");
  std::vector<double> dist;
  grid_path(g, cell, {-1, -1}, &dist);
  // First goal: the reachable cell farthest from the door.
  int best = -1;
  for (size_t i = 0; i < dist.size(); ++i)
    if (dist[i] < 1e18 && (best < 0 || dist[i] > dist[size_t(best)])) best = int(i);
  std::vector<Eigen::Vector2d> path = grid_path(g, cell, {best % g.nx, best / g.nx});

  const int n = int(std::ceil(duration * kTickHz)) + 2;
  std::vector<BodyState> out;
  out.reserve(size_t(n));
  Eigen::Vector2d p = start.head<2>();
  double v = 0, w = 0, phase = 0, pause = rng.uniform(0.6, 1.0);
  const double v_max = rng.uniform(0.7, 1.0);
  size_t along = 0;  // index of the path point being approached
  for (int i = 0; i < n; ++i) {
    const double dt = 1 / kTickHz;
    double v_cmd = 0, w_cmd = 0;
    if (pause > 0) {
      pause -= dt;
    } else if (path.size() < 2 || along >= path.size() || (path.back() - p).norm() < 0.15) {
      // Arrived: stop, then choose another spot at least 1.5 m away.
      pause = rng.uniform(0.5, 1.5);
      cell = g.index(p);
      std::vector<Eigen::Vector2d> next;
      for (int tries = 0; tries < 60 && next.size() < 2; ++tries) {
        const int c = rng.integer(0, int(g.free.size()) - 1);
        if (!g.free[size_t(c)] || (g.center(c % g.nx, c / g.nx) - p).norm() < 1.5) continue;
        next = grid_path(g, cell, {c % g.nx, c / g.nx});
      }
      path = next;
      along = 0;
    } else {
      while (along + 1 < path.size() && (path[along] - p).norm() < 0.35)
        ++along;  // look-ahead point
      const Eigen::Vector2d d = path[along] - p;
      double err = std::atan2(d.y(), d.x()) - yaw;
      err = std::remainder(err, 2 * std::numbers::pi);
      w_cmd = std::clamp(2.5 * err, -1.6, 1.6);
      const double to_end = (path.back() - p).norm();
      v_cmd = v_max * std::pow(std::max(0.0, std::cos(err)), 2) * std::min(1.0, to_end / 1.0 + 0.1);
    }
    v += (v_cmd - v) * dt / 0.25;
    w += (w_cmd - w) * dt / 0.2;
    yaw += w * dt;
    p += v * dt * Eigen::Vector2d(std::cos(yaw), std::sin(yaw));
    phase += v / 0.65 * dt;  // steps of 65 cm
    out.push_back({p.x(), p.y(), yaw, v / v_max, phase});
  }
  return out;
}

Eigen::Isometry3d camera_pose(const BodyState& b, double t, double belt, double pitch,
                              const double sway[6]) {
  // Gait: a bob per step, a sideways sway per stride, roll and pitch wobble; a standing person
  // sways a little too.
  const double gait = std::min(1.0, b.speed);
  const double bob = (0.004 + 0.014 * gait) * std::sin(2 * std::numbers::pi * b.phase);
  const double side = (0.008 + 0.02 * gait) * std::sin(std::numbers::pi * b.phase + sway[0]) +
                      0.006 * std::sin(2 * std::numbers::pi * sway[1] * t);
  const double roll = (0.01 + 0.025 * gait) * std::sin(std::numbers::pi * b.phase + sway[2]) +
                      0.01 * std::sin(2 * std::numbers::pi * sway[3] * t);
  const double nod = 0.02 * std::sin(2 * std::numbers::pi * sway[4] * t + sway[5]) +
                     0.015 * gait * std::sin(2 * std::numbers::pi * b.phase + 1.0);
  const Eigen::Vector3d left(-std::sin(b.yaw), std::cos(b.yaw), 0);
  Eigen::Isometry3d body = Eigen::Isometry3d::Identity();
  body.translation() = Eigen::Vector3d(b.x, b.y, 0) + side * left + Eigen::Vector3d(0, 0, bob);
  body.linear() = (Eigen::AngleAxisd(b.yaw, Eigen::Vector3d::UnitZ()) *
                   Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()) *
                   Eigen::AngleAxisd(nod, Eigen::Vector3d::UnitY()))
                      .toRotationMatrix();
  Eigen::Isometry3d cam = Eigen::Isometry3d::Identity();
  cam.translation() = Eigen::Vector3d(0.15, 0, belt);
  cam.linear() =
      Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()).toRotationMatrix() * body_from_optical();
  return body * cam;
}

Eigen::Isometry3d interpolate(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double f) {
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.translation() = a.translation() + f * (b.translation() - a.translation());
  out.linear() = Eigen::Quaterniond(a.rotation())
                     .slerp(f, Eigen::Quaterniond(b.rotation()))
                     .toRotationMatrix();
  return out;
}

float quantise(double v, double unit) { return float(std::round(v / unit) * unit); }

}  // namespace

Motion make_motion(const Room& room, const SimOptions& options) {
  validate(options);
  Rng rng(mix(options.seed, 0x4d4f544e /* MOTN */));
  const double belt = rng.uniform(0.95, 1.05), pitch = rng.uniform(10, 20) * std::numbers::pi / 180;
  double sway[6];
  for (double& s : sway) s = rng.uniform(0.15, 0.5);
  sway[0] *= 4, sway[2] *= 4, sway[5] *= 4;  // phases
  const std::vector<BodyState> body = options.path == "walk"
                                          ? plan_walk(room, options.duration_s, rng)
                                          : plan_spin(room, options.duration_s, rng);
  std::vector<Eigen::Isometry3d> ticks(body.size());
  for (size_t i = 0; i < body.size(); ++i)
    ticks[i] = camera_pose(body[i], i / kTickHz, belt, pitch, sway);

  Motion m;
  auto pose_at = [&](double t) {
    const double f = t * kTickHz;
    const size_t i = std::min(size_t(f), ticks.size() - 2);
    return interpolate(ticks[i], ticks[i + 1], f - double(i));
  };
  const int frames = int(std::floor(options.duration_s * options.fps + 1e-9));
  for (int k = 0; k < frames; ++k) {
    const double t = std::llround(k * 1e6 / options.fps) * 1e-6;
    m.camera.push_back({t, pose_at(t)});
  }

  // IMU at 200 Hz: every third tick, central differences over one tick.
  Rng noise(mix(options.seed, 0x494d5530 /* IMU0 */));
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero(), accel_bias = Eigen::Vector3d::Zero();
  if (options.noise)
    for (int a = 0; a < 3; ++a)
      gyro_bias[a] = noise.normal(0, 0.003), accel_bias[a] = noise.normal(0, 0.04);
  const double dt = 1 / kTickHz;
  const int stride = int(kTickHz / kImuHz);
  for (size_t j = size_t(stride); j + 1 < ticks.size() && j / kTickHz <= options.duration_s;
       j += size_t(stride)) {
    const Eigen::Matrix3d R = ticks[j].rotation();
    const Eigen::AngleAxisd turn(ticks[j - 1].rotation().transpose() * ticks[j + 1].rotation());
    const Eigen::Vector3d gyro = turn.axis() * turn.angle() / (2 * dt);
    auto imu_at = [&](size_t i) { return ticks[i] * kImuOffset; };
    const Eigen::Vector3d acc_world = (imu_at(j + 1) - 2 * imu_at(j) + imu_at(j - 1)) / (dt * dt);
    const Eigen::Vector3d specific = R.transpose() * (acc_world + Eigen::Vector3d(0, 0, kGravity));
    ImuSample s;
    s.timestamp_ns = int64_t(std::llround(j / kTickHz * 1e9));
    if (options.noise) {
      for (int a = 0; a < 3; ++a) {
        gyro_bias[a] += noise.normal(0, 1e-4 * std::sqrt(1 / kImuHz));
        // BMI085 noise densities (~0.014 deg/s/sqrt(Hz), ~175 ug/sqrt(Hz)) at 200 Hz, quantised to
        // the L515's report units (0.1 deg/s, 0.001 g).
        s.gyro[a] = quantise(gyro[a] + gyro_bias[a] + noise.normal(0, 0.0035),
                             0.1 * std::numbers::pi / 180);
        s.accel[a] =
            quantise(specific[a] + accel_bias[a] + noise.normal(0, 0.025), 0.001 * kGravity);
      }
    } else {
      s.gyro = gyro.cast<float>();
      s.accel = specific.cast<float>();
    }
    m.imu.push_back(s);
  }
  return m;
}

}  // namespace hida::sim
