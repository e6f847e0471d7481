// `hida bench sensor`: frames/s through the FrameRing at 1024x768 (+ rgb), the copy cost per
// frame against a plain memcpy of the same bytes, and the L515 portrait re-map against memcpy.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstring>
#include <thread>

#include "hida/core/cli.hpp"
#include "hida/sensor/sensor.hpp"
#include "v4l2.hpp"

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Best of `reps` timings of fn(), in seconds.
template <typename F>
double best_of(int reps, F&& fn) {
  double best = 1e30;
  for (int r = 0; r < reps; ++r) {
    const auto t0 = Clock::now();
    fn();
    best = std::min(best, seconds_since(t0));
  }
  return best;
}

int run(int argc, char** argv) {
  CLI::App app{"FrameRing throughput and per-frame copy cost at 1024x768"};
  double duration = 2.0;
  app.add_option("--seconds", duration, "length of the ring throughput run");
  HIDA_CLI_PARSE(app, argc, argv);
  using namespace hida;
  using namespace hida::sensor;
  constexpr int W = 1024, H = 768;

  DepthFrame src;
  src.resize(W, H, true);
  for (size_t i = 0; i < src.depth.size(); ++i) src.depth[i] = uint16_t(i * 7);
  for (size_t i = 0; i < src.rgb.size(); ++i) src.rgb[i] = uint8_t(i);
  const size_t bytes = src.depth.size() * 2 + src.rgb.size();
  std::printf("frame: %dx%d depth + rgb = %.2f MB\n", W, H, bytes / 1e6);

  // Baseline: memcpy of the same bytes into warm, preallocated buffers.
  DepthFrame dst;
  dst.resize(W, H, true);
  const int n = 200;
  const double t_memcpy =
      best_of(5,
              [&] {
                for (int i = 0; i < n; ++i) {
                  std::memcpy(dst.depth.data(), src.depth.data(), src.depth.size() * 2);
                  std::memcpy(dst.rgb.data(), src.rgb.data(), src.rgb.size());
                }
              }) /
      n;

  // The ring's per-frame copy: push (into a slot) + pop (out of it), single thread.
  FrameRing ring(4, W, H, true);
  std::vector<ImuSample> imu;
  const double t_ring = best_of(5,
                                [&] {
                                  for (int i = 0; i < n; ++i) {
                                    ring.push(src);
                                    ring.pop(dst, imu, std::chrono::milliseconds(0));
                                  }
                                }) /
                        n;
  std::printf(
      "copy per frame: memcpy %.3f ms (%.1f GB/s); ring push+pop %.3f ms = 2 copies, %.2fx memcpy per copy\n",
      t_memcpy * 1e3, bytes / t_memcpy / 1e9, t_ring * 1e3, t_ring / 2 / t_memcpy);

  // Throughput with a producer thread filling slots in place (as SensorThread's sources do) and
  // the consumer copying out, both flat out, over `duration` seconds.
  FrameRing live(8, W, H, true);
  std::atomic<bool> stop{false};
  std::thread producer([&] {
    // Fills each slot in place as a source does (one frame's worth of writes), then publishes.
    uint64_t seq = 0;
    while (!stop.load(std::memory_order_relaxed)) {
      DepthFrame& f = live.write_slot();
      f.sequence = seq++;
      f.width = W;
      f.height = H;
      std::memcpy(f.depth.data(), src.depth.data(), src.depth.size() * 2);
      std::memcpy(f.rgb.data(), src.rgb.data(), src.rgb.size());
      live.publish();
    }
    live.close();
  });
  uint64_t received = 0;
  const auto t0 = Clock::now();
  while (seconds_since(t0) < duration)
    if (live.pop(dst, imu, std::chrono::milliseconds(100)) == ReadStatus::frame) ++received;
  const double elapsed = seconds_since(t0);
  stop = true;
  while (live.pop(dst, imu, std::chrono::milliseconds(100)) == ReadStatus::frame) ++received;
  producer.join();
  const auto st = live.stats();
  const double fps = received / elapsed;
  std::printf(
      "ring throughput: %.0f frames/s delivered (%llu published, %llu dropped, exact: %s), %.1f GB/s\n",
      fps, (unsigned long long)st.published, (unsigned long long)st.dropped,
      st.published == st.popped + st.dropped ? "yes" : "NO", fps * bytes / 1e9);

  // The driver's per-frame work on an L515 XGA frame: the portrait re-map vs a memcpy.
  std::vector<uint16_t> raw(size_t(W) * H), out(size_t(W) * H);
  for (size_t i = 0; i < raw.size(); ++i) raw[i] = uint16_t(i);
  const double t_copy16 = best_of(5,
                                  [&] {
                                    for (int i = 0; i < 50; ++i)
                                      std::memcpy(out.data(), raw.data(), raw.size() * 2);
                                  }) /
                          50;
  const double t_remap = best_of(5,
                                 [&] {
                                   for (int i = 0; i < 50; ++i)
                                     remap_portrait(raw.data(), H, W, H, out.data());
                                 }) /
                         50;
  std::printf("portrait re-map 1024x768 z16: %.3f ms vs memcpy %.3f ms (%.2fx)\n", t_remap * 1e3,
              t_copy16 * 1e3, t_remap / t_copy16);

  // Targets: 10x the L515's 30 Hz through the ring; each copy and the re-map within 10 % of
  // the 33 ms frame period, so the sensor thread stays a small share of one core.
  hida::cli::print_goal("ring_fps_1024x768", fps, "frames/s", ">=", 300);
  hida::cli::print_goal("ring_copy_ms_1024x768", t_ring / 2 * 1e3, "ms", "<=", 3.3);
  hida::cli::print_goal("remap_ms_1024x768", t_remap * 1e3, "ms", "<=", 3.3);
  return 0;
}

}  // namespace

extern const hida::cli::Command hida_bench_sensor;
const hida::cli::Command hida_bench_sensor = {
    "sensor", "FrameRing throughput and copy cost at 1024x768", &run};
