// simulate(): room + motion + rendering; the ground-truth fusion; the TUM folder writer.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <thread>
#include <unordered_map>

#include <nlohmann/json.hpp>

#include "hida/core/settings.hpp"
#include "hida/core/error.hpp"
#include "hida/core/files.hpp"
#include "hida/sensor/sensor.hpp"
#include "hida/sim/sim.hpp"
#include "sim/random.hpp"

namespace hida::sim {

void validate(const SimOptions& o) {
  if (o.path != "spin" && o.path != "walk")
    fail("unknown path '%s' (expected spin or walk)", o.path.c_str());
  l515_intrinsics(o.width, o.height);
  if (!(o.duration_s > 0) || !(o.duration_s <= 3600))
    fail("duration must be in (0, 3600] seconds, got %g", o.duration_s);
  if (!(o.fps > 0) || !(o.fps <= 120)) fail("fps must be in (0, 120], got %g", o.fps);
  if (o.duration_s * o.fps < 1) fail("duration %g s at %g fps gives no frame", o.duration_s, o.fps);
  if (o.threads < 0 || o.threads > kMaxThreads)
    fail("threads must be in [0, %d] (0 = one per core), got %d", kMaxThreads, o.threads);
}

namespace {

int thread_count(const SimOptions& o) {
  return o.threads > 0 ? o.threads : std::max(1, int(std::thread::hardware_concurrency()));
}

int64_t frame_time_ns(const Pose& p) { return int64_t(std::llround(p.timestamp * 1e6)) * 1000; }

// Runs job(k) for k in [0, n) on `threads` threads; rethrows the first error.
template <class Job>
void parallel_for(int n, int threads, Job job) {
  std::atomic<int> next{0};
  std::exception_ptr error;
  std::atomic<bool> failed{false};
  auto worker = [&] {
    for (int k; !failed && (k = next++) < n;) {
      try {
        job(k);
      } catch (...) {
        if (!failed.exchange(true)) error = std::current_exception();
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::min(threads, n); ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

// Per-voxel sums in integers (0.1 mm, colour units) and exact label votes, so that the result
// does not depend on the order in which frames are added or partial maps merged.
class GroundTruthFuser {
 public:
  GroundTruthFuser(const Room& room, double voxel) : room_(room), voxel_(voxel) {
    if (!(voxel > 0)) fail("fuse_ground_truth: voxel size must be positive, got %g", voxel);
  }

  static int frame_stride(double fps) { return std::max(1, int(std::lround(fps / 6))); }

  void add(const DepthFrame& f, const std::vector<uint16_t>& instance,
           const Eigen::Isometry3d& world_from_camera) {
    const Eigen::Matrix3d R = world_from_camera.rotation();
    const Eigen::Vector3d t = world_from_camera.translation();
    for (int v = 0; v < f.height; v += 2)
      for (int u = 0; u < f.width; u += 2) {
        const size_t i = size_t(v) * f.width + u;
        if (!f.depth[i] || !instance[i]) continue;
        const Eigen::Vector3d p =
            R * f.intrinsics.back_project(u, v, f.depth[i] * double(f.depth_unit)) + t;
        const int64_t q[3] = {std::llround(p.x() * 1e4), std::llround(p.y() * 1e4),
                              std::llround(p.z() * 1e4)};
        uint64_t key = 0;
        for (int a = 0; a < 3; ++a)
          key = (key << 21) | (uint64_t(int64_t(std::floor(p[a] / voxel_)) + (1 << 20)) & 0x1fffff);
        Voxel& vx = voxels_[key];
        for (int a = 0; a < 3; ++a) vx.sum[a] += q[a];
        for (int c = 0; c < 3; ++c) vx.rgb[c] += f.rgb[3 * i + c];
        ++vx.n;
        vote(vx, instance[i], 1);
      }
  }

  void merge(const GroundTruthFuser& other) {
    for (const auto& [key, o] : other.voxels_) {
      Voxel& v = voxels_[key];
      for (int a = 0; a < 3; ++a) v.sum[a] += o.sum[a], v.rgb[a] += o.rgb[a];
      v.n += o.n;
      for (const auto& [id, count] : o.votes) vote(v, id, count);
    }
  }

  PointCloud cloud() const {
    std::vector<uint64_t> keys;
    keys.reserve(voxels_.size());
    for (const auto& kv : voxels_) keys.push_back(kv.first);
    std::sort(keys.begin(), keys.end());
    PointCloud out;
    out.reserve(keys.size());
    out.rgb.reserve(keys.size());
    out.semantic.reserve(keys.size());
    out.instance.reserve(keys.size());
    for (uint64_t key : keys) {
      const Voxel& v = voxels_.at(key);
      const double n = double(v.n);
      out.xyz.emplace_back(float(v.sum[0] / n * 1e-4), float(v.sum[1] / n * 1e-4),
                           float(v.sum[2] / n * 1e-4));
      out.rgb.push_back({uint8_t((v.rgb[0] + v.n / 2) / v.n), uint8_t((v.rgb[1] + v.n / 2) / v.n),
                         uint8_t((v.rgb[2] + v.n / 2) / v.n)});
      uint16_t best = 0;
      uint32_t best_count = 0;
      for (const auto& [id, count] : v.votes)
        if (count > best_count || (count == best_count && id < best)) best = id, best_count = count;
      const RoomObject* o = room_.object(best);
      out.semantic.push_back(o ? o->nyu40_id : 0);
      out.instance.push_back(best);
    }
    return out;
  }

 private:
  struct Voxel {
    int64_t sum[3] = {0, 0, 0};
    uint64_t rgb[3] = {0, 0, 0};
    uint32_t n = 0;
    std::vector<std::pair<uint16_t, uint32_t>> votes;
  };
  static void vote(Voxel& v, uint16_t id, uint32_t count) {
    for (auto& [i, c] : v.votes)
      if (i == id) {
        c += count;
        return;
      }
    v.votes.push_back({id, count});
  }

  const Room& room_;
  double voxel_;
  std::unordered_map<uint64_t, Voxel> voxels_;
};

// ---- files -----------------------------------------------------------------------------------

std::string describe(const SimOptions& o) {
  return strprintf("hida sim --seed %llu --path %s --resolution %dx%d --duration %g%s",
                   (unsigned long long)o.seed, o.path.c_str(), o.width, o.height, o.duration_s,
                   o.noise ? "" : " --no-noise");
}

// Everything but the frames: lists, trajectory, IMU, intrinsics, room files.
void write_metadata(const sensor::TumWriter& out, const SimOptions& o, const Room& room,
                    const CameraIntrinsics& k, const std::vector<Pose>& poses,
                    const std::vector<ImuSample>& imu, const PointCloud& scan) {
  const std::string origin = describe(o), dir = out.dir();
  std::string gt = "# ground truth trajectory (world_from_camera, optical frame)\n# file: '" +
                   origin + "'\n# timestamp tx ty tz qx qy qz qw\n";
  std::vector<int64_t> times;
  for (const Pose& p : poses) {
    gt += format_tum_line(p) + "\n";
    times.push_back(frame_time_ns(p));
  }
  write_text_file_atomically(dir + "/groundtruth.txt", gt);
  sensor::TumFolderInfo info;
  info.origin = origin;
  info.sensor = "simulated Intel RealSense L515";
  info.intrinsics = k;
  info.fps = o.fps;
  info.imu_hz = 200;
  info.depth_min_m = kL515MinRange;
  info.depth_max_m = kL515MaxRange;
  info.imu_from_camera_m = {-0.01245, 0.01642, 0.00057};
  out.finish(info, times, true, imu);

  nlohmann::ordered_json oj;
  oj["generator"] = origin;
  oj["seed"] = o.seed;
  oj["kind"] = room.kind;
  oj["ceiling_height"] = room.ceiling_height;
  for (const auto& p : room.footprint) oj["footprint"].push_back({p.x(), p.y()});
  const Eigen::Vector3d dp = room.doorway.translation();
  oj["doorway"] = {
      {"position", {dp.x(), dp.y(), dp.z()}},
      {"yaw", std::atan2(room.doorway.rotation()(1, 0), room.doorway.rotation()(0, 0))}};
  oj["sunlit_windows"] = room.sunlit_windows;
  oj["objects"] = nlohmann::ordered_json::array();
  for (const RoomObject& ob : room.objects)
    oj["objects"].push_back(
        {{"instance_id", ob.instance_id},
         {"nyu40_id", ob.nyu40_id},
         {"class", ob.class_name},
         {"center", {ob.center.x(), ob.center.y(), ob.center.z()}},
         {"half_extents", {ob.half_extents.x(), ob.half_extents.y(), ob.half_extents.z()}},
         {"yaw", ob.yaw}});
  write_text_file_atomically(dir + "/objects.json", oj.dump(2) + "\n");
  write_ply(dir + "/room.ply", room.surface_samples(0.02));
  write_ply(dir + "/scan.ply", scan);
}

}  // namespace

Recording simulate(const SimOptions& options) {
  validate(options);
  Recording rec;
  rec.options = options;
  rec.room = generate_room(options.seed, options.furniture);
  rec.intrinsics = l515_intrinsics(options.width, options.height);
  Motion motion = make_motion(rec.room, options);
  rec.groundtruth = std::move(motion.camera);
  rec.imu = std::move(motion.imu);
  const int n = int(rec.groundtruth.size());
  rec.frames.resize(size_t(n));
  rec.instance_images.resize(size_t(n));
  const Renderer renderer(rec.room, rec.intrinsics);
  parallel_for(n, thread_count(options), [&](int k) {
    DepthFrame& f = rec.frames[size_t(k)];
    renderer.render(rec.groundtruth[size_t(k)].world_from_sensor, options.noise,
                    mix(options.seed, uint64_t(k), 0x4652), f, rec.instance_images[size_t(k)]);
    f.timestamp_ns = frame_time_ns(rec.groundtruth[size_t(k)]);
    f.sequence = uint64_t(k);
  });
  return rec;
}

PointCloud fuse_ground_truth(const Recording& rec, double voxel_m) {
  GroundTruthFuser fuser(rec.room, voxel_m);
  const int stride = GroundTruthFuser::frame_stride(rec.options.fps);
  for (size_t k = 0; k < rec.frames.size(); k += size_t(stride))
    fuser.add(rec.frames[k], rec.instance_images[k], rec.groundtruth[k].world_from_sensor);
  return fuser.cloud();
}

void write_recording(const Recording& rec, const std::string& dir) {
  const sensor::TumWriter out(dir);
  parallel_for(int(rec.frames.size()), thread_count(rec.options),
               [&](int k) { out.write_frame(rec.frames[size_t(k)]); });
  write_metadata(out, rec.options, rec.room, rec.intrinsics, rec.groundtruth, rec.imu,
                 fuse_ground_truth(rec, 0.02));
}

void simulate_to_folder(const SimOptions& options, const std::string& dir,
                        const std::function<void()>& frame_written) {
  validate(options);
  const sensor::TumWriter out(dir);
  const Room room = generate_room(options.seed, options.furniture);
  const CameraIntrinsics k = l515_intrinsics(options.width, options.height);
  const Motion motion = make_motion(room, options);
  const Renderer renderer(room, k);
  const int threads = thread_count(options), stride = GroundTruthFuser::frame_stride(options.fps);
  std::vector<GroundTruthFuser> fusers(size_t(threads), GroundTruthFuser(room, 0.02));
  std::atomic<int> next{0};
  std::exception_ptr error;
  std::atomic<bool> failed{false};
  auto worker = [&](int t) {
    DepthFrame f;
    std::vector<uint16_t> instance;
    for (int i; !failed && (i = next++) < int(motion.camera.size());) {
      try {
        const Pose& pose = motion.camera[size_t(i)];
        renderer.render(pose.world_from_sensor, options.noise,
                        mix(options.seed, uint64_t(i), 0x4652), f, instance);
        f.timestamp_ns = frame_time_ns(pose);
        f.sequence = uint64_t(i);
        out.write_frame(f);
        if (i % stride == 0) fusers[size_t(t)].add(f, instance, pose.world_from_sensor);
        if (frame_written) frame_written();
      } catch (...) {
        if (!failed.exchange(true)) error = std::current_exception();
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker, t);
  worker(0);
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
  for (int t = 1; t < threads; ++t) fusers[0].merge(fusers[size_t(t)]);
  write_metadata(out, options, room, k, motion.camera, motion.imu, fusers[0].cloud());
}

}  // namespace hida::sim
