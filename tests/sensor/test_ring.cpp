#include <gtest/gtest.h>

#include <thread>

#include "hida/sensor/sensor.hpp"

using namespace hida;
using namespace hida::sensor;
using namespace std::chrono_literals;

namespace {

void fill(DepthFrame& f, uint64_t seq) {
  f.resize(4, 2, false);
  f.sequence = seq;
  f.timestamp_ns = int64_t(seq) * 1000;
  for (auto& d : f.depth) d = uint16_t(seq);
}

}  // namespace

TEST(FrameRing, DeliversInOrderAndCopiesPayload) {
  FrameRing ring(4, 4, 2, false);
  for (uint64_t i = 1; i <= 3; ++i) {
    fill(ring.write_slot(), i);
    ring.publish();
  }
  DepthFrame out;
  std::vector<ImuSample> imu;
  for (uint64_t i = 1; i <= 3; ++i) {
    ASSERT_EQ(ring.pop(out, imu, 0ms), ReadStatus::frame);
    EXPECT_EQ(out.sequence, i);
    EXPECT_EQ(out.depth.size(), 8u);
    EXPECT_EQ(out.depth[7], uint16_t(i));
  }
  EXPECT_EQ(ring.pop(out, imu, 20ms), ReadStatus::timeout);
}

TEST(FrameRing, DropsOldestWhenFullAndCountsExactly) {
  FrameRing ring(3, 4, 2, false);
  for (uint64_t i = 1; i <= 10; ++i) {
    fill(ring.write_slot(), i);
    ring.publish();
  }
  auto st = ring.stats();
  EXPECT_EQ(st.published, 10u);
  EXPECT_EQ(st.dropped, 7u);
  EXPECT_EQ(ring.size(), 3u);
  DepthFrame out;
  std::vector<ImuSample> imu;
  for (uint64_t want : {8u, 9u, 10u}) {
    ASSERT_EQ(ring.pop(out, imu, 0ms), ReadStatus::frame);
    EXPECT_EQ(out.sequence, want);
    EXPECT_EQ(out.depth[0], uint16_t(want));
  }
  ring.close();
  EXPECT_EQ(ring.pop(out, imu, 100ms), ReadStatus::end);
  st = ring.stats();
  EXPECT_EQ(st.published, st.popped + st.dropped);
}

TEST(FrameRing, ImuSurvivesDroppedFramesAndSplitsAtFrameTime) {
  FrameRing ring(1, 4, 2, false, 16);
  std::vector<ImuSample> batch(3);
  for (uint64_t i = 1; i <= 3; ++i) {
    for (int k = 0; k < 3; ++k) batch[k].timestamp_ns = int64_t(i) * 1000 - 300 + k * 100;
    ring.push_imu(batch);
    fill(ring.write_slot(), i);
    ring.publish();
  }
  // One later sample that belongs to the next frame.
  ImuSample late;
  late.timestamp_ns = 3500;
  ring.push_imu(std::span(&late, 1));
  DepthFrame out;
  std::vector<ImuSample> imu;
  ASSERT_EQ(ring.pop(out, imu, 0ms), ReadStatus::frame);
  EXPECT_EQ(out.sequence, 3u);  // frames 1 and 2 were dropped ...
  EXPECT_EQ(ring.stats().dropped, 2u);
  ASSERT_EQ(imu.size(), 9u);  // ... but all their IMU samples arrive, in order
  for (size_t k = 1; k < imu.size(); ++k) EXPECT_LT(imu[k - 1].timestamp_ns, imu[k].timestamp_ns);
  EXPECT_EQ(imu.back().timestamp_ns, 2900);
}

TEST(FrameRing, ImuQueueIsBoundedAndCountsRefusals) {
  FrameRing ring(2, 4, 2, false, 4);
  std::vector<ImuSample> batch(6);
  ring.push_imu(batch);
  EXPECT_EQ(ring.stats().imu_dropped, 2u);
}

TEST(FrameRing, CloseWakesAWaitingConsumer) {
  FrameRing ring(2, 4, 2, false);
  std::thread closer([&] {
    std::this_thread::sleep_for(50ms);
    ring.close();
  });
  DepthFrame out;
  std::vector<ImuSample> imu;
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(ring.pop(out, imu, 5000ms), ReadStatus::end);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 3000ms);
  closer.join();
}

TEST(FrameRing, WaitForRoomHoldsTheProducerUntilAFrameIsTaken) {
  FrameRing ring(2, 4, 2, false);
  EXPECT_TRUE(ring.wait_for_room(0ms));
  for (uint64_t i = 1; i <= 2; ++i) {
    fill(ring.write_slot(), i);
    ring.publish();
  }
  EXPECT_FALSE(ring.wait_for_room(20ms));  // full, nobody taking
  std::thread consumer([&] {
    std::this_thread::sleep_for(50ms);
    DepthFrame out;
    std::vector<ImuSample> imu;
    EXPECT_EQ(ring.pop(out, imu, 0ms), ReadStatus::frame);
  });
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_TRUE(ring.wait_for_room(5000ms));
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 3000ms);  // woken, not timed out
  consumer.join();
  fill(ring.write_slot(), 3);
  ring.publish();
  EXPECT_EQ(ring.stats().dropped, 0u);
}

TEST(FrameRing, PushCopiesAForeignFrame) {
  FrameRing ring(2, 4, 2, true);
  DepthFrame f;
  fill(f, 5);
  f.rgb.assign(24, 7);
  ring.push(f);
  DepthFrame out;
  std::vector<ImuSample> imu;
  ASSERT_EQ(ring.pop(out, imu, 0ms), ReadStatus::frame);
  EXPECT_EQ(out.sequence, 5u);
  EXPECT_EQ(out.rgb.size(), 24u);
  EXPECT_EQ(out.rgb[23], 7);
}

TEST(SensorOptions, FollowTheConfigSensorSection) {
  Settings c;
  c.camera.width = 1024;
  c.camera.height = 768;
  c.ring_capacity = 5;
  c.stall_timeout_s = 0.5;
  c.reconnect_max_s = 2.0;
  const SensorThreadOptions t = thread_options(c);
  EXPECT_EQ(t.ring_capacity, 5u);
  EXPECT_EQ(t.stall_timeout, std::chrono::milliseconds(500));
  EXPECT_EQ(t.reconnect_max, std::chrono::milliseconds(2000));
  EXPECT_EQ(t.height, 768);
}
