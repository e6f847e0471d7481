// Producer/consumer stress on the FrameRing; the `threads` label runs it under ThreadSanitizer.
#include <gtest/gtest.h>

#include <thread>

#include "hida/sensor/sensor.hpp"

using namespace hida;
using namespace hida::sensor;
using namespace std::chrono_literals;

TEST(FrameRingStress, ExactAccountingUnderContention) {
  constexpr uint64_t kFrames = 20000;
  FrameRing ring(4, 32, 16, false, 64);
  std::thread producer([&] {
    ImuSample s;
    for (uint64_t i = 1; i <= kFrames; ++i) {
      s.timestamp_ns = int64_t(i) * 10 - 5;
      ring.push_imu(std::span(&s, 1));
      DepthFrame& f = ring.write_slot();
      f.sequence = i;
      f.timestamp_ns = int64_t(i) * 10;
      // Every pixel carries the sequence so a torn frame (read while written) is detected.
      for (auto& d : f.depth) d = uint16_t(i);
      ring.publish();
      if (i % 64 == 0) std::this_thread::yield();
    }
    ring.close();
  });

  DepthFrame out;
  std::vector<ImuSample> imu;
  uint64_t received = 0, last = 0, torn = 0, imu_count = 0;
  int64_t last_imu = 0;
  bool imu_ordered = true;
  for (;;) {
    const ReadStatus s = ring.pop(out, imu, 2000ms);
    if (s == ReadStatus::end) break;
    ASSERT_EQ(s, ReadStatus::frame);
    ASSERT_GT(out.sequence, last);  // strictly increasing: no frame twice, none reordered
    last = out.sequence;
    for (uint16_t d : out.depth) torn += d != uint16_t(out.sequence);
    for (const auto& x : imu) {
      imu_ordered &= x.timestamp_ns > last_imu && x.timestamp_ns <= out.timestamp_ns;
      last_imu = x.timestamp_ns;
    }
    imu_count += imu.size();
    imu.clear();
    ++received;
    if (received % 97 == 0) std::this_thread::sleep_for(50us);  // fall behind now and then
  }
  producer.join();
  const auto st = ring.stats();
  EXPECT_EQ(torn, 0u);
  EXPECT_TRUE(imu_ordered);
  EXPECT_EQ(last, kFrames);  // the newest frame always survives
  EXPECT_EQ(st.published, kFrames);
  EXPECT_EQ(st.popped, received);
  EXPECT_EQ(st.published, st.popped + st.dropped);
  EXPECT_EQ(imu_count + st.imu_dropped, kFrames);
}

// A replay read as fast as it is tracked: the producer waits for room, so every frame arrives,
// in order and whole, however the consumer's pace varies.
TEST(FrameRingStress, LosslessHandOverDeliversEveryFrame) {
  constexpr uint64_t kFrames = 5000;
  FrameRing ring(3, 32, 16, false);
  std::thread producer([&] {
    for (uint64_t i = 1; i <= kFrames; ++i) {
      if (!ring.wait_for_room(5000ms)) {
        ADD_FAILURE() << "no room within 5 s at frame " << i;
        break;
      }
      DepthFrame& f = ring.write_slot();
      f.sequence = i;
      for (auto& d : f.depth) d = uint16_t(i);
      ring.publish();
    }
    ring.close();
  });
  DepthFrame out;
  std::vector<ImuSample> imu;
  uint64_t received = 0, torn = 0;
  bool in_order = true;
  for (;;) {
    const ReadStatus s = ring.pop(out, imu, 2000ms);
    if (s == ReadStatus::end) break;
    ASSERT_EQ(s, ReadStatus::frame);
    in_order &= out.sequence == received + 1;
    for (uint16_t d : out.depth) torn += d != uint16_t(out.sequence);
    ++received;
    if (received % 53 == 0) std::this_thread::sleep_for(200us);  // the tracker falls behind
  }
  producer.join();
  EXPECT_EQ(received, kFrames);
  EXPECT_TRUE(in_order);
  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(ring.stats().dropped, 0u);
}
