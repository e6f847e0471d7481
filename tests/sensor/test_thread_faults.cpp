// The sensor thread's boundary: whatever a source throws becomes the recoverable "recording
// unreadable" fault and the end of the stream, never an exception that ends the process.
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <new>
#include <optional>
#include <stdexcept>
#include <system_error>
#include <thread>

#include "hida/sensor/sensor.hpp"

using namespace hida;
using namespace hida::sensor;
using namespace std::chrono_literals;

namespace {

// A recording whose every read throws `E`, as a folder that may not be read or a file that
// shrank does.
template <typename E>
class ThrowingSource final : public FrameSource {
 public:
  explicit ThrowingSource(E e) : e_(std::move(e)) {}
  SourceInfo info() const override {
    SourceInfo i;
    i.frame_count = 10;
    return i;
  }
  ReadStatus read(DepthFrame&, std::vector<ImuSample>&, std::chrono::milliseconds) override {
    throw e_;
  }
  std::string last_fault() const override { return ""; }

 private:
  E e_;
};

// Runs a sensor thread over the source and returns its first fault event, once the ring ended.
template <typename E>
std::optional<SensorEvent> first_fault(E e) {
  SensorThreadOptions o;
  o.width = o.height = 4;
  SensorThread t([e] { return std::make_unique<ThrowingSource<E>>(e); }, o);
  t.start();
  DepthFrame f;
  std::vector<ImuSample> imu;
  EXPECT_EQ(t.ring().pop(f, imu, 5000ms), ReadStatus::end);
  while (auto ev = t.next_event(1000ms))
    if (ev->kind == SensorEvent::Kind::fault) return ev;
  return std::nullopt;
}

}  // namespace

TEST(SensorThread, AnyExceptionFromARecordingIsTheUnreadableFault) {
  const auto fs_error = first_fault(
      std::filesystem::filesystem_error("status", std::filesystem::path("/rec/depth/1.png"),
                                        std::make_error_code(std::errc::permission_denied)));
  ASSERT_TRUE(fs_error);
  EXPECT_EQ(fs_error->message, kRecordingUnreadable);
  EXPECT_NE(fs_error->detail.find("/rec/depth/1.png"), std::string::npos) << fs_error->detail;
  const auto bad_alloc = first_fault(std::bad_alloc());
  ASSERT_TRUE(bad_alloc);
  EXPECT_EQ(bad_alloc->message, kRecordingUnreadable);
}

TEST(SensorThread, AnOpenerThatThrowsAnyExceptionIsAFaultEventAndARetry) {
  SensorThreadOptions o;
  o.width = o.height = 4;
  o.reconnect_initial = 10ms;
  std::atomic<int> tries{0};
  SensorThread t(
      [&]() -> std::unique_ptr<FrameSource> {
        ++tries;
        throw std::filesystem::filesystem_error("directory_iterator",
                                                std::filesystem::path("/rec/depth"),
                                                std::make_error_code(std::errc::permission_denied));
      },
      o);
  t.start();
  const auto ev = t.next_event(5000ms);
  ASSERT_TRUE(ev);
  EXPECT_EQ(ev->kind, SensorEvent::Kind::fault);
  EXPECT_NE(ev->detail.find("/rec/depth"), std::string::npos) << ev->detail;
  for (int i = 0; i < 100 && tries < 2; ++i) std::this_thread::sleep_for(10ms);
  EXPECT_GE(tries.load(), 2);
  t.stop();
}
