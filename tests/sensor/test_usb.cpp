// The USB side of a live camera: hot-plug events end the read loop's back-off, a stalled camera's
// port is reset, and libusb itself starts and stops cleanly on a machine without a camera.
#include <gtest/gtest.h>

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "hida/core/error.hpp"
#include "hida/sensor/sensor.hpp"

using namespace hida;
using namespace hida::sensor;
using namespace std::chrono_literals;

namespace {

// A DeviceWatch the test drives: arrive() is a camera plugged in; resets are recorded.
class ScriptedWatch final : public DeviceWatch {
 public:
  uint64_t changes() const override {
    std::lock_guard lock(mutex_);
    return arrivals_;
  }
  bool wait_for_change(std::stop_token& stop, uint64_t since,
                       std::chrono::milliseconds timeout) override {
    std::unique_lock lock(mutex_);
    return cv_.wait_for(lock, stop, timeout, [&] { return arrivals_ != since; });
  }
  bool reset(const std::string& usb_port) override {
    {
      std::lock_guard lock(mutex_);
      resets_.push_back(usb_port);
    }
    cv_.notify_all();
    return true;
  }
  void arrive() {
    {
      std::lock_guard lock(mutex_);
      ++arrivals_;
    }
    cv_.notify_all();
  }
  // The ports reset so far, once there is one or `timeout` has passed.
  std::vector<std::string> resets(std::chrono::milliseconds timeout) {
    std::unique_lock lock(mutex_);
    cv_.wait_for(lock, timeout, [&] { return !resets_.empty(); });
    return resets_;
  }

 private:
  mutable std::mutex mutex_;
  std::condition_variable_any cv_;
  uint64_t arrivals_ = 0;
  std::vector<std::string> resets_;
};

// A live camera that streams nothing: every read times out.
class SilentCamera final : public FrameSource {
 public:
  SourceInfo info() const override {
    SourceInfo i;
    i.kind = "l515";
    i.usb_port = "3-2.1";
    return i;
  }
  ReadStatus read(DepthFrame&, std::vector<ImuSample>&, std::chrono::milliseconds t) override {
    std::this_thread::sleep_for(std::min(t, std::chrono::milliseconds(20)));
    return ReadStatus::timeout;
  }
  std::string last_fault() const override { return ""; }
};

SensorThreadOptions small(DeviceWatch& watch) {
  SensorThreadOptions o;
  o.width = o.height = 4;
  o.read_timeout = 20ms;
  o.devices = &watch;
  return o;
}

}  // namespace

TEST(UsbPort, ParsesTheKernelsPortNames) {
  const auto a = parse_usb_port("2-1.3");
  ASSERT_TRUE(a);
  EXPECT_EQ(a->bus, 2);
  EXPECT_EQ(a->ports, (std::vector<int>{1, 3}));
  ASSERT_TRUE(parse_usb_port("1-4"));
  EXPECT_EQ(parse_usb_port("1-4")->ports, (std::vector<int>{4}));
  for (const char* bad : {"", "2", "2-", "-1", "2-1..3", "2-0", "x-1", "2-1.x", "2-1.",
                          "2-1.2.3.4.5.6.7.8", "300-1", "2-1 "})
    EXPECT_FALSE(parse_usb_port(bad)) << bad;
}

// On a machine without a camera (CI): libusb comes up or says why, a wait ends at its timeout,
// a reset of a port that holds nothing is refused, and the watch stops promptly.
TEST(UsbWatch, StartsWaitsAndStopsWithoutACamera) {
  const auto start = std::chrono::steady_clock::now();
  {
    UsbWatch watch;
    std::stop_source stop;
    std::stop_token token = stop.get_token();
    EXPECT_FALSE(watch.wait_for_change(token, watch.changes(), 100ms));
    EXPECT_FALSE(watch.reset("9-9.9"));
    EXPECT_FALSE(watch.reset("not a port"));
    EXPECT_EQ(watch.changes(), 0u);
  }
  EXPECT_LT(std::chrono::steady_clock::now() - start, 5s);
}

TEST(SensorThread, ACameraPluggedInEndsTheBackOff) {
  ScriptedWatch watch;
  SensorThreadOptions o = small(watch);
  o.reconnect_initial = 60s;  // without the hot-plug event the retry would come a minute later
  o.stall_timeout = 60s;
  std::atomic<int> opens{0};
  SensorThread t(
      [&]() -> std::unique_ptr<FrameSource> {
        if (opens++ == 0) fail("no RealSense camera found");
        return std::make_unique<SilentCamera>();
      },
      o);
  t.start();
  auto first = t.next_event(5000ms);
  ASSERT_TRUE(first);
  EXPECT_EQ(first->kind, SensorEvent::Kind::fault);
  watch.arrive();
  auto second = t.next_event(5000ms);
  ASSERT_TRUE(second) << "no reconnect after the camera arrived";
  EXPECT_EQ(second->kind, SensorEvent::Kind::reconnected);
  EXPECT_EQ(opens.load(), 2);
  t.stop();
}

TEST(SensorThread, AStalledCameraHasItsUsbPortReset) {
  ScriptedWatch watch;
  SensorThreadOptions o = small(watch);
  o.stall_timeout = 100ms;
  o.reconnect_initial = 60s;
  SensorThread t([] { return std::make_unique<SilentCamera>(); }, o);
  t.start();
  auto stalled = t.next_event(5000ms);
  ASSERT_TRUE(stalled);
  EXPECT_EQ(stalled->message, "stream stalled");
  EXPECT_EQ(watch.resets(5000ms), (std::vector<std::string>{"3-2.1"}));
  t.stop();  // interrupts the minute-long back-off
}
