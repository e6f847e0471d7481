// The V4L2 driver against the scripted fake camera (tests/sensor/fake_v4l2.hpp).
#include <limits>
#include <numbers>
#include <gtest/gtest.h>

#include "shared_data.hpp"
#include "fake_v4l2.hpp"
#include "fixtures.hpp"
#include "hida/core/error.hpp"
#include "sensor/v4l2.hpp"

using namespace hida;
using namespace hida::sensor;
using namespace hida::sensor::test;
using namespace std::chrono_literals;

namespace {

LiveOptions small(const FakeCamera& cam) {
  LiveOptions o;
  o.width = cam.width;
  o.height = cam.height;
  o.action_gap = std::chrono::milliseconds(0);  // tested on its own below
  return o;
}

std::unique_ptr<FrameSource> open_fake(FakeCamera& cam) {
  return open_live_camera(cam, find_camera(cam, "live"), small(cam));
}

}  // namespace

TEST(LiveDiscovery, FindsTheL515PinsBySysfsIdAndFourcc) {
  FakeCamera cam;
  const CameraNodes n = find_camera(cam, "auto");
  EXPECT_EQ(n.family, CameraFamily::l500);
  EXPECT_EQ(n.pid, 0x0B64);
  EXPECT_EQ(n.depth, "/dev/video0");  // Z16
  EXPECT_EQ(n.ir, "/dev/video2");     // GREY; video1 is a metadata node
  EXPECT_EQ(n.usb, "2-1.4");
  EXPECT_EQ(cam.open_fds(), 0);
  EXPECT_NE(error_of([&] { find_camera(cam, "d400"); }).find("no RealSense camera found"),
            std::string::npos);
  FakeCamera other;
  other.pid = 0x1234;
  EXPECT_NE(error_of([&] { find_camera(other, "live"); }).find("no RealSense camera found"),
            std::string::npos);
}

TEST(LiveDiscovery, ListsEveryCameraWithModelSerialSpeedAndNodes) {
  FakeCamera cam;
  cam.with_imu = true;
  const std::vector<CameraNodes> all = find_cameras(cam);
  ASSERT_EQ(all.size(), 1u);
  EXPECT_STREQ(camera_model(all[0].pid), "L515");
  EXPECT_EQ(all[0].serial, "f0245678");  // the sysfs newline dropped
  EXPECT_EQ(all[0].usb_speed, "5000");
  EXPECT_EQ(all[0].depth, "/dev/video0");
  EXPECT_EQ(all[0].metadata, std::vector<std::string>{"/dev/video1"});
  EXPECT_FALSE(all[0].accel.empty());
  EXPECT_EQ(cam.open_fds(), 0);
  FakeCamera none;
  none.pid = 0x1234;
  EXPECT_TRUE(find_cameras(none).empty());
}

TEST(LiveCamera, L515StreamsRemappedFramesWithCalibrationFromHwm) {
  FakeCamera cam;
  {
    auto src = open_fake(cam);
    const SourceInfo info = src->info();
    EXPECT_EQ(info.kind, "l515");
    EXPECT_EQ(info.frame_count, -1);
    EXPECT_FLOAT_EQ(info.depth_unit, 0.00025f);  // 0.001 / znorm 4
    EXPECT_FLOAT_EQ(float(info.intrinsics.fx),
                    6.3f);  // the landscape (world) model matched by size
    EXPECT_FLOAT_EQ(float(info.intrinsics.cx), 3.4f);
    // GVD, depth intrinsics, free-fall off (p1 = 0), each a 1024-byte packet with magic 0xCDAB.
    EXPECT_EQ(cam.opcodes(), (std::vector<uint32_t>{kHwmGvd, kHwmDepthIntrinsics, kHwmFallDetect}));
    const auto ff = cam.last_request(kHwmFallDetect);
    ASSERT_EQ(ff.size(), 1024u);
    EXPECT_EQ(ff[0] | ff[1] << 8, 20);
    EXPECT_EQ(ff[2] | ff[3] << 8, 0xCDAB);
    EXPECT_EQ(ff[8], 0);
    // Depth asked portrait (6 wide, 8 tall), IR too.
    const auto log = cam.log();
    EXPECT_EQ(log.front(), "S_FMT /dev/video0 Z16  6x8");

    cam.push(FakeCamera::Step::frame, 6);
    DepthFrame f;
    std::vector<ImuSample> imu;
    for (uint32_t seq = 0; seq < 6; ++seq) {
      ASSERT_EQ(src->read(f, imu, 100ms), ReadStatus::frame);
      EXPECT_EQ(f.sequence, seq);
      ASSERT_EQ(f.width, 8);
      ASSERT_EQ(f.height, 6);
      for (int y = 0; y < 6; ++y)
        for (int x = 0; x < 8; ++x)  // output(y, x) = raw(W-1-x, H-1-y)
          ASSERT_EQ(f.depth[y * 8 + x], FakeCamera::raw_value(7 - x, 5 - y, seq)) << x << "," << y;
    }
    // Buffers come back in queue order and each is requeued right after it was read.
    std::vector<std::string> dq;
    for (const auto& l : cam.log())
      if (l.rfind("DQBUF", 0) == 0) dq.push_back(l);
    EXPECT_EQ(dq, (std::vector<std::string>{"DQBUF 0", "DQBUF 1", "DQBUF 2", "DQBUF 3", "DQBUF 0",
                                            "DQBUF 1"}));
    EXPECT_EQ(src->read(f, imu, 20ms), ReadStatus::timeout);  // nothing scripted: stalled
    EXPECT_GT(cam.open_fds(), 0);
    EXPECT_EQ(cam.mapped(), 8);  // 4 depth + 4 IR buffers
  }
  EXPECT_EQ(cam.open_fds(), 0);
  EXPECT_EQ(cam.mapped(), 0);
}

TEST(LiveCamera, FreeFallDetectionIsLeftAloneWhenAsked) {
  FakeCamera cam;
  LiveOptions o = small(cam);
  o.disable_free_fall = false;
  auto src = open_live_camera(cam, find_camera(cam, "l515"), o);
  EXPECT_EQ(cam.opcodes(), (std::vector<uint32_t>{kHwmGvd, kHwmDepthIntrinsics}));
}

TEST(LiveCamera, L515StartAndStopKeepTheFirmwareActionGap) {
  FakeCamera cam;
  LiveOptions o = small(cam);
  o.action_gap = std::chrono::milliseconds(150);
  const auto t0 = std::chrono::steady_clock::now();
  { auto a = open_live_camera(cam, find_camera(cam, "l515"), o); }  // start + stop
  { auto b = open_live_camera(cam, find_camera(cam, "l515"), o); }  // start + stop
  // Four actions, each at least 150 ms after the previous one.
  EXPECT_GE(std::chrono::steady_clock::now() - t0, std::chrono::milliseconds(3 * 150));
}

TEST(LiveCamera, EagainAndShortPayloadsAreSkippedNotFatal) {
  FakeCamera cam;
  auto src = open_fake(cam);
  cam.push(FakeCamera::Step::eagain);
  cam.push(FakeCamera::Step::short_frame);
  cam.push(FakeCamera::Step::eagain);
  cam.push(FakeCamera::Step::frame);
  DepthFrame f;
  std::vector<ImuSample> imu;
  ASSERT_EQ(src->read(f, imu, 200ms), ReadStatus::frame);
  EXPECT_EQ(f.sequence, 1u);  // sequence 0 was the short one
}

TEST(LiveCamera, EnodevMidStreamIsAFaultThatReleasesEverything) {
  FakeCamera cam;
  auto src = open_fake(cam);
  cam.push(FakeCamera::Step::frame, 2);
  cam.push(FakeCamera::Step::enodev);
  DepthFrame f;
  std::vector<ImuSample> imu;
  ASSERT_EQ(src->read(f, imu, 100ms), ReadStatus::frame);
  ASSERT_EQ(src->read(f, imu, 100ms), ReadStatus::frame);
  EXPECT_EQ(src->read(f, imu, 100ms), ReadStatus::fault);
  EXPECT_EQ(src->last_fault(), "camera unplugged");
  EXPECT_EQ(cam.open_fds(), 0);  // released at the fault, before the source is destroyed
  EXPECT_EQ(cam.mapped(), 0);
  EXPECT_EQ(src->read(f, imu, 10ms), ReadStatus::fault);
}

TEST(LiveCamera, RefusedFormatIsANamedErrorWithoutLeaks) {
  for (bool adjust : {false, true}) {
    FakeCamera cam;
    cam.adjust_format = adjust;
    LiveOptions o = small(cam);
    o.width = 16;  // not offered
    const std::string e = error_of([&] { open_live_camera(cam, find_camera(cam, "live"), o); });
    EXPECT_NE(e.find("format refused"), std::string::npos) << e;
    EXPECT_EQ(cam.open_fds(), 0);
    EXPECT_EQ(cam.mapped(), 0);
  }
}

TEST(LiveCamera, TruncatedOrErrorHwmRepliesAreRejected) {
  struct Case {
    const char* what;
    std::function<std::vector<uint8_t>(FakeCamera&, uint32_t, const std::vector<uint8_t>&)> reply;
  };
  const std::vector<Case> cases = {
      {"outside 0..1016",
       [](FakeCamera& c, uint32_t op, const std::vector<uint8_t>& r) {
         auto good = c.good_reply(op, r);
         if (op == kHwmDepthIntrinsics) {
           const uint32_t bad = 2000;
           std::memcpy(good.data() + 1020, &bad, 4);
         }
         return good;
       }},
      {"need 128",
       [](FakeCamera& c, uint32_t op, const std::vector<uint8_t>& r) {
         // The length field says only 40 bytes of the table came back.
         return op == kHwmDepthIntrinsics ? FakeCamera::reply(op, std::vector<uint8_t>(128, 1), 40)
                                          : c.good_reply(op, r);
       }},
      {"-25 (TableIsEmpty)",
       [](FakeCamera& c, uint32_t op, const std::vector<uint8_t>& r) {
         return op == kHwmDepthIntrinsics ? FakeCamera::reply(uint32_t(-25), {})
                                          : c.good_reply(op, r);
       }},
      {"-38 (IllegalHwState)",
       [](FakeCamera& c, uint32_t op, const std::vector<uint8_t>& r) {
         return op == kHwmFallDetect ? FakeCamera::reply(uint32_t(-38), {}) : c.good_reply(op, r);
       }},
  };
  for (const auto& c : cases) {
    FakeCamera cam;
    cam.hwm = [&](uint32_t op, const std::vector<uint8_t>& r) { return c.reply(cam, op, r); };
    const std::string e = error_of([&] { open_fake(cam); });
    EXPECT_NE(e.find(c.what), std::string::npos) << e;
    EXPECT_EQ(cam.open_fds(), 0);
    EXPECT_EQ(cam.mapped(), 0);
  }
}

TEST(LiveCamera, D400DepthIntrinsicsComeFromItsCoefficientsTable) {
  FakeCamera cam;
  cam.pid = 0x0B07;  // D435
  cam.l500 = false;
  auto src = open_fake(cam);
  EXPECT_EQ(src->info().kind, "d400");
  EXPECT_FLOAT_EQ(src->info().depth_unit, 0.001f);
  // GVD for the firmware, then GETINTCAL of table 25 (parameter 1 at byte 8).
  EXPECT_EQ(cam.opcodes(), (std::vector<uint32_t>{kHwmGvd, kHwmGetCalibrationTable}));
  uint32_t table_id = 0;
  std::memcpy(&table_id, cam.last_request(kHwmGetCalibrationTable).data() + 8, 4);
  EXPECT_EQ(table_id, 25u);
  // 8x6 is not in the table: librealsense scales the 1920x1080 entry (fake_v4l2.hpp).
  const CameraIntrinsics k = src->info().intrinsics;
  EXPECT_NEAR(k.fx, 1380.0 * 8 / 1920, 1e-5);
  EXPECT_NEAR(k.fy, 1381.0 * 6 / 1080, 1e-5);
  EXPECT_NEAR(k.cx, 955.0 * 8 / 1920, 1e-5);
  EXPECT_NEAR(k.cy, 541.0 * 6 / 1080, 1e-5);
  cam.push(FakeCamera::Step::frame);
  DepthFrame f;
  std::vector<ImuSample> imu;
  ASSERT_EQ(src->read(f, imu, 100ms), ReadStatus::frame);
  EXPECT_EQ(f.depth[2 * 8 + 5], FakeCamera::raw_value(2, 5, 0));  // landscape, as it comes
  EXPECT_NEAR(f.intrinsics.fx, k.fx, 1e-9);
}

TEST(LiveCamera, D400WithoutAUsableTableStreamsOnNominalIntrinsics) {
  const double nominal_fx = 8 / 2.0 / std::tan(87.0 * std::numbers::pi / 360.0);
  const std::vector<std::function<std::vector<uint8_t>(FakeCamera&, uint32_t)>> tables = {
      [](FakeCamera&, uint32_t) { return FakeCamera::reply(uint32_t(-25), {}); },  // no table
      [](FakeCamera& c, uint32_t op) {  // one byte changed after the CRC was taken
        auto r = c.good_reply(op, {});
        r[4 + 300] ^= 1;
        return r;
      },
      [](FakeCamera&, uint32_t op) {  // cut short by the length field
        return FakeCamera::reply(op, std::vector<uint8_t>(576, 7), 100);
      },
  };
  for (const auto& table : tables) {
    FakeCamera cam;
    cam.pid = 0x0B5C;  // D455
    cam.l500 = false;
    cam.hwm = [&](uint32_t op, const std::vector<uint8_t>& r) {
      return op == kHwmGetCalibrationTable ? table(cam, op) : cam.good_reply(op, r);
    };
    auto src = open_fake(cam);
    EXPECT_NEAR(src->info().intrinsics.fx, nominal_fx, 1e-9);
    cam.push(FakeCamera::Step::frame);
    DepthFrame f;
    std::vector<ImuSample> imu;
    EXPECT_EQ(src->read(f, imu, 100ms), ReadStatus::frame);
  }
}

TEST(LiveCamera, FirmwareVersionIsAskedOnTheDepthNode) {
  FakeCamera cam;
  EXPECT_EQ(camera_firmware(cam, find_camera(cam, "live")), "1.5.8.1");
  EXPECT_EQ(cam.open_fds(), 0);
  cam.hwm = [](uint32_t, const std::vector<uint8_t>&) {
    return FakeCamera::reply(uint32_t(-7), {});
  };
  EXPECT_NE(error_of([&] { camera_firmware(cam, find_camera(cam, "live")); }).find("HWNotReady"),
            std::string::npos);
  EXPECT_EQ(cam.open_fds(), 0);
}

TEST(LiveCamera, ImuFromIioIsScaledFlippedAndStamped) {
  FakeCamera cam;
  cam.with_imu = true;
  auto src = open_fake(cam);
  EXPECT_TRUE(src->info().has_imu);
  const auto w = cam.written();
  EXPECT_EQ(w.at("/sys/bus/iio/devices/iio:device0/in_accel_sampling_frequency"),
            "2");  // 200 Hz selector
  EXPECT_EQ(w.at("/sys/bus/iio/devices/iio:device1/buffer/enable"), "1");
  EXPECT_EQ(w.at("/sys/bus/iio/devices/iio:device0/current_timestamp_clock"), "monotonic");
  cam.push_imu(99'000'000'000, 100, 1000);  // gyro 10 deg/s, accel 1 g on x
  cam.push(FakeCamera::Step::frame);
  DepthFrame f;
  std::vector<ImuSample> imu;
  ASSERT_EQ(src->read(f, imu, 100ms), ReadStatus::frame);
  ASSERT_EQ(imu.size(), 1u);
  EXPECT_EQ(imu[0].timestamp_ns, 99'000'000'000);
  EXPECT_NEAR(imu[0].gyro.x(), -10 * std::numbers::pi / 180, 1e-5);  // x flipped
  EXPECT_NEAR(imu[0].gyro.y(), 20 * std::numbers::pi / 180, 1e-5);
  EXPECT_NEAR(imu[0].gyro.z(), -30 * std::numbers::pi / 180, 1e-5);  // z flipped
  EXPECT_NEAR(imu[0].accel.x(), -9.80665, 1e-4);
  src.reset();
  EXPECT_EQ(cam.open_fds(), 0);
}

TEST(HwmPacket, LayoutAndReplyChecks) {
  const std::vector<uint8_t> data = {1, 2, 3};
  const auto p = hwm_request(0x43, 0x243, 2, 3, 4, data);
  ASSERT_EQ(p.size(), 1024u);
  EXPECT_EQ(p[0] | p[1] << 8, 24 + 3 - 4);
  EXPECT_EQ(p[4], 0x43);
  EXPECT_EQ(p[8] | p[9] << 8, 0x243);
  EXPECT_EQ(p[24], 1);
  EXPECT_EQ(p[27], 0);
  EXPECT_NE(
      error_of([] { hwm_payload(std::vector<uint8_t>(100), 0x10); }).find("expected exactly 1024"),
      std::string::npos);
  EXPECT_NE(
      error_of([] { hwm_payload(FakeCamera::reply(0x11, {}), 0x10); }).find("device answered 17"),
      std::string::npos);
  EXPECT_EQ(hwm_payload(FakeCamera::reply(0x10, {9, 8}), 0x10).size(), 2u);
}

// librealsense's get_d400_intrinsic_by_resolution_coefficients_table on the same bytes: the entry
// of that size as stored; a size not in the table scaled from 1920x1080; an unset entry (fx == fy,
// ppx == ppy) an ideal camera. The calibration is the real one of the shared D435 recording, as
// librealsense reported it into the bag's camera_info.
TEST(D400Calibration, GivesWhatLibrealsenseReportsForTheSameTable) {
  HIDA_REQUIRE_SHARED_DATA("realsense_d435_bag");
  const CameraIntrinsics d435 =
      open_source(hida::test::shared_data("realsense_d435_bag/single_depth_color_640x480.bag"),
                  false, {})
          ->info()
          .intrinsics;
  ASSERT_NEAR(d435.fx, 390.431, 1e-3);
  std::vector<float> rect(16 * 4, 0.f);
  const float at_640x480[4] = {float(d435.fx), float(d435.fy), float(d435.cx), float(d435.cy)};
  std::copy_n(at_640x480, 4, rect.begin() + 2 * 4);  // res_640_480 is index 2
  const float at_1920x1080[4] = {1171.3f, 1171.3f, 994.2f, 544.9f};
  std::copy_n(at_1920x1080, 4, rect.begin());
  const float unset[4] = {1.f, 1.f, 2.f, 2.f};  // res_848_480, index 3
  std::copy_n(unset, 4, rect.begin() + 3 * 4);
  std::vector<uint8_t> table = FakeCamera::d400_table(rect, -50.08f);

  const D400Calibration at_vga = parse_d400_coefficients(table, 640, 480);
  EXPECT_FLOAT_EQ(float(at_vga.intrinsics.fx), at_640x480[0]);
  EXPECT_FLOAT_EQ(float(at_vga.intrinsics.fy), at_640x480[1]);
  EXPECT_FLOAT_EQ(float(at_vga.intrinsics.cx), at_640x480[2]);
  EXPECT_FLOAT_EQ(float(at_vga.intrinsics.cy), at_640x480[3]);
  EXPECT_FLOAT_EQ(at_vga.baseline_mm, 50.08f);  // stored negative, reported as its magnitude

  const CameraIntrinsics scaled = parse_d400_coefficients(table, 1024, 576).intrinsics;
  EXPECT_FLOAT_EQ(float(scaled.fx), 1171.3f * 1024 / 1920);
  EXPECT_FLOAT_EQ(float(scaled.fy), 1171.3f * 576 / 1080);
  EXPECT_FLOAT_EQ(float(scaled.cx), 994.2f * 1024 / 1920);
  EXPECT_FLOAT_EQ(float(scaled.cy), 544.9f * 576 / 1080);

  const CameraIntrinsics ideal = parse_d400_coefficients(table, 848, 480).intrinsics;
  EXPECT_FLOAT_EQ(float(ideal.fx), 1272.f);
  EXPECT_FLOAT_EQ(float(ideal.fy), 1272.f);
  EXPECT_FLOAT_EQ(float(ideal.cx), 424.f);
  EXPECT_FLOAT_EQ(float(ideal.cy), 240.f);

  // Garbage is refused by name, never read past its end.
  auto refused = [](std::vector<uint8_t> t, int w, int h) {
    return error_of([&] { parse_d400_coefficients(t, w, h); });
  };
  std::vector<uint8_t> flipped = table;
  flipped[300] ^= 0x40;
  EXPECT_NE(refused(flipped, 640, 480).find("CRC-32"), std::string::npos);
  EXPECT_NE(
      refused(std::vector<uint8_t>(table.begin(), table.end() - 1), 640, 480).find("need 576"),
      std::string::npos);
  std::vector<uint8_t> not_a_number = table;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(&not_a_number[256 + 2 * 16], &nan, 4);
  FakeCamera::seal_d400_table(not_a_number);
  EXPECT_NE(refused(not_a_number, 640, 480).find("no usable intrinsics"), std::string::npos);
  EXPECT_NE(refused(table, 0, 480).find("no size"), std::string::npos);
}

TEST(HwmPacket, FirmwareVersionIsBytes12To15MostSignificantLast) {
  std::vector<uint8_t> gvd(20, 0);
  gvd[12] = 50;
  gvd[13] = 0;
  gvd[14] = 13;
  gvd[15] = 5;
  EXPECT_EQ(firmware_version(gvd), "5.13.0.50");
  EXPECT_NE(error_of([] { firmware_version(std::vector<uint8_t>(15)); }).find("15 bytes"),
            std::string::npos);
}

TEST(PortraitRemap, MatchesTheAntiTransposeOnALabelledGrid) {
  // 1024x768 output from a 768-wide, 1024-tall raw frame.
  const int W = 1024, H = 768;
  std::vector<uint16_t> raw(size_t(W) * H), out(size_t(W) * H);
  for (int r = 0; r < W; ++r)
    for (int c = 0; c < H; ++c) raw[size_t(r) * H + c] = uint16_t(r * 37 + c * 11);
  remap_portrait(raw.data(), H, W, H, out.data());
  for (int y = 0; y < H; y += 7)
    for (int x = 0; x < W; x += 5)
      ASSERT_EQ(out[size_t(y) * W + x], raw[size_t(W - 1 - x) * H + (H - 1 - y)]);
}

TEST(SensorThread, UnplugStallAndReplugBecomeEventsAndReconnect) {
  FakeCamera cam;
  SensorThreadOptions o;
  o.width = cam.width;
  o.height = cam.height;
  o.read_timeout = 20ms;
  o.stall_timeout = 150ms;
  o.reconnect_initial = 10ms;
  o.reconnect_max = 40ms;
  SensorThread t([&] { return open_fake(cam); }, o);
  cam.push(FakeCamera::Step::frame, 3);
  t.start();
  DepthFrame f;
  std::vector<ImuSample> imu;
  for (int i = 0; i < 3; ++i) ASSERT_EQ(t.ring().pop(f, imu, 2000ms), ReadStatus::frame);

  // No frames: "stream stalled", then it reconnects to the (still present) camera.
  auto e = t.next_event(3000ms);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->message, "stream stalled");
  e = t.next_event(3000ms);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->kind, SensorEvent::Kind::reconnected);

  // Unplugged mid-stream: one event, quiet retries while it is gone, reconnect on replug.
  cam.push(FakeCamera::Step::frame);
  ASSERT_EQ(t.ring().pop(f, imu, 2000ms), ReadStatus::frame);
  cam.unplug();
  e = t.next_event(3000ms);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->message, "camera unplugged");
  std::this_thread::sleep_for(150ms);
  EXPECT_EQ(cam.open_fds(), 0);
  EXPECT_FALSE(t.next_event(0ms));  // retries while unplugged stay quiet
  cam.replug();
  e = t.next_event(3000ms);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->kind, SensorEvent::Kind::reconnected);
  cam.push(FakeCamera::Step::frame);
  ASSERT_EQ(t.ring().pop(f, imu, 2000ms), ReadStatus::frame);
  t.stop();
  EXPECT_EQ(cam.open_fds(), 0);
  EXPECT_EQ(cam.mapped(), 0);
  EXPECT_GE(t.reconnects(), 2u);
}

TEST(SensorThread, RefusedFormatIsASpeakableEvent) {
  FakeCamera cam;
  SensorThreadOptions o;
  o.reconnect_initial = 10ms;
  SensorThread t(
      [&] {
        LiveOptions lo = small(cam);
        lo.width = 1024;  // the fake offers 8x6 only
        lo.height = 768;
        return open_live_camera(cam, find_camera(cam, "l515"), lo);
      },
      o);
  t.start();
  auto e = t.next_event(3000ms);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->message, "format refused");
  EXPECT_NE(e->detail.find("/dev/video0: format refused: Z16  768x1024"), std::string::npos)
      << e->detail;
  t.stop();
  EXPECT_EQ(cam.open_fds(), 0);
}

TEST(SensorThread, RecordingEndsTheRingAndStopIsPrompt) {
  HIDA_REQUIRE_SHARED_DATA("tum_rgbd");
  SensorThread t([] { return open_source(HIDA_SHARED_DIR "/data/tum_rgbd/fr1_xyz"); });
  t.start();
  DepthFrame f;
  std::vector<ImuSample> imu;
  int n = 0;
  while (t.ring().pop(f, imu, 2000ms) == ReadStatus::frame) ++n;
  EXPECT_EQ(n, 2);
  auto e = t.next_event(1000ms);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->kind, SensorEvent::Kind::end);

  // A camera that never appears: stop() still returns at once.
  SensorThread idle(
      []() -> std::unique_ptr<FrameSource> { hida::fail("no RealSense camera found"); });
  idle.start();
  e = idle.next_event(1000ms);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->message, "camera not found");
  EXPECT_EQ(e->detail, "no RealSense camera found");
  const auto t0 = std::chrono::steady_clock::now();
  idle.stop();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 1000ms);
}
