// The audio threads: speaker (queue, priority, barge-in, WAV and ALSA file sinks), listener
// (file and ALSA capture, reconnect), headset button. No sound card: ALSA's file PCM under a
// temporary HOME stands in for the headset.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <linux/input.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <span>
#include <thread>
#include <vector>

#include "hida/core/error.hpp"
#include "hida/voice/voice.hpp"

using namespace hida::voice;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

namespace {

std::string tmp_dir(const std::string& name) {
  const std::string d = std::string(HIDA_TEST_TMP) + "/" + name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

RecognizerOptions defaults() { return {}; }

// Wake phrase, pause, command, pause: what a wearer says, with a faint noise floor.
Audio wake_and_command() {
  Audio a;
  // A sentence first: a cold decoder's cepstral mean is off until it has heard some speech (a
  // live listener has, long before the wearer's first wake).
  for (const std::string& t :
       {std::string("good morning"), defaults().wake_phrase, std::string("find the chair")}) {
    a.samples.resize(a.samples.size() + 16000, 0);
    // the wake phrase said clearly (detection rates are the benchmark's business)
    const Audio s = resample(synthesize(t, {"en-us", 150, 50}), kCaptureRate);
    a.samples.insert(a.samples.end(), s.samples.begin(), s.samples.end());
  }
  a.samples.resize(a.samples.size() + 16000, 0);
  add_noise(a, 25, 5);
  return a;
}

// Paced like a device (20 ms per period); records how each item ended.
class PacedSink final : public AudioSink {
 public:
  int rate() const override { return 16000; }
  void write(std::span<const int16_t> s) override {
    std::this_thread::sleep_for(std::chrono::microseconds(s.size() * 1000000 / 16000));
    std::lock_guard l(mu);
    ++writes;
    samples += s.size();
  }
  void drop() override { end("drop"); }
  void drain() override { end("drain"); }
  std::vector<std::pair<std::string, int>> ends() {
    std::lock_guard l(mu);
    return ends_;
  }
  size_t total() {
    std::lock_guard l(mu);
    return samples;
  }

 private:
  void end(const char* how) {
    std::lock_guard l(mu);
    ends_.emplace_back(how, writes);
    writes = 0;
  }
  std::mutex mu;
  int writes = 0;
  size_t samples = 0;
  std::vector<std::pair<std::string, int>> ends_;
};

struct Collector {
  std::mutex mu;
  std::condition_variable cv;
  std::vector<Recognition> events;
  std::vector<ListenerStatus> status;
  bool wait_end(std::chrono::seconds timeout) {
    std::unique_lock l(mu);
    return cv.wait_for(l, timeout, [&] {
      return std::any_of(status.begin(), status.end(),
                         [](auto& s) { return s.kind == ListenerStatus::Kind::end; });
    });
  }
  bool wait_events(size_t n, std::chrono::seconds timeout) {
    std::unique_lock l(mu);
    return cv.wait_for(l, timeout, [&] { return events.size() >= n; });
  }
  auto on_event() {
    return [this](const Recognition& r) {
      std::lock_guard l(mu);
      events.push_back(r);
      cv.notify_all();
    };
  }
  auto on_status() {
    return [this](const ListenerStatus& s) {
      std::lock_guard l(mu);
      status.push_back(s);
      cv.notify_all();
    };
  }
};

void expect_wake_then_find_chair(Collector& c) {
  std::lock_guard l(c.mu);
  ASSERT_GE(c.events.size(), 2u);
  EXPECT_EQ(c.events[0].kind, Recognition::Kind::wake);
  EXPECT_EQ(c.events[1].kind, Recognition::Kind::command);
  EXPECT_EQ(parse_command(c.events[1].words), parse_command("find the chair"));
}

// ALSA reads ~/.asoundrc once per process, so every ALSA test shares one HOME whose `default` is
// a file PCM: playback lands in played.raw, capture reads in.raw.
const std::string& alsa_home() {
  static const std::string dir = [] {
    const std::string d = tmp_dir("alsa_home");
    std::ofstream rc(d + "/.asoundrc");
    rc << "pcm.!default {\n  type file\n  slave.pcm \"null\"\n  file \"" << d << "/played.raw\"\n"
       << "  format \"raw\"\n  infile \"" << d << "/in.raw\"\n}\n";
    rc.close();
    std::ofstream(d + "/in.raw").close();
    setenv("HOME", d.c_str(), 1);
    return d;
  }();
  return dir;
}

}  // namespace

TEST(Speaker, SpeaksIntoAWavFile) {
  const std::string dir = tmp_dir("wav");
  std::atomic<int> idle_calls{0};
  {
    Speaker sp(std::make_unique<WavFileSink>(dir + "/out.wav", 16000), {});
    sp.set_on_idle([&] { ++idle_calls; });
    sp.play(Earcon::listening);
    sp.say("Three chairs and a table.");
    ASSERT_TRUE(sp.wait_idle(10s));
  }
  const Audio a = read_audio(dir + "/out.wav");
  EXPECT_EQ(a.rate, 16000);
  const double expected = make_earcon(Earcon::listening, 16000).duration_s() +
                          synthesize("Three chairs and a table.").duration_s();
  EXPECT_NEAR(a.duration_s(), expected, 0.05);
  EXPECT_GT(rms_dbfs(a.samples), -35);
  EXPECT_GE(idle_calls.load(), 1);
}

// A stereo headset that keeps what it is given, unpaced.
class StereoSink final : public AudioSink {
 public:
  int rate() const override { return 16000; }
  int channels() const override { return 2; }
  void write(std::span<const int16_t> s) override {
    std::lock_guard lock(mu_);
    samples_.insert(samples_.end(), s.begin(), s.end());
  }
  void drop() override {}
  void drain() override {}
  // Energy of the left and right channels, and of the frames where they differ (the beacon's).
  void energies(double& left, double& right, size_t& differing) const {
    std::lock_guard lock(mu_);
    left = right = 0;
    differing = 0;
    for (size_t i = 0; i + 1 < samples_.size(); i += 2) {
      left += double(samples_[i]) * samples_[i];
      right += double(samples_[i + 1]) * samples_[i + 1];
      differing += samples_[i] != samples_[i + 1];
    }
  }

 private:
  mutable std::mutex mu_;
  std::vector<int16_t> samples_;
};

// The beacon after a find: ticks on the side of the pan, none once stopped, and never taken for
// speech (the dialogue's "speech done" would end an answer that is still being given).
TEST(Speaker, BeaconTicksArePannedAndAreNotSpeech) {
  for (double pan : {-1.0, 0.0, 0.6}) {
    auto owner = std::make_unique<StereoSink>();
    StereoSink* sink = owner.get();
    std::atomic<int> idle_calls{0};
    Speaker sp(std::move(owner), {});
    sp.set_on_idle([&] { ++idle_calls; });
    sp.set_beacon(pan, 0.1);
    for (int i = 0; i < 500 && sp.beacon_ticks() < 3; ++i) std::this_thread::sleep_for(10ms);
    ASSERT_GE(sp.beacon_ticks(), 3u) << "pan " << pan;
    EXPECT_TRUE(sp.idle());
    sp.stop_beacon();
    const uint64_t ticks = sp.beacon_ticks();
    std::this_thread::sleep_for(400ms);
    EXPECT_LE(sp.beacon_ticks(), ticks + 1) << "ticks went on after stop_beacon";
    EXPECT_EQ(idle_calls.load(), 0);
    double left = 0, right = 0;
    size_t differing = 0;
    sink->energies(left, right, differing);
    ASSERT_GT(left + right, 0);
    if (pan < 0) { EXPECT_GT(left, 100 * right); }
    if (pan == 0) { EXPECT_NEAR(left / right, 1.0, 0.01); }
    if (pan > 0) {
      EXPECT_GT(right, 3 * left);  // 0.6: mostly right, a little left
    }
  }
}

TEST(Speaker, SpeechOnAStereoHeadsetIsInBothEars) {
  auto owner = std::make_unique<StereoSink>();
  StereoSink* sink = owner.get();
  Speaker sp(std::move(owner), {});
  sp.say("Chair, two metres, one o'clock.");
  ASSERT_TRUE(sp.wait_idle(10s));
  double left = 0, right = 0;
  size_t differing = 0;
  sink->energies(left, right, differing);
  EXPECT_GT(left, 0);
  EXPECT_EQ(differing, 0u);
}

TEST(Speaker, BargeInStopsSpeechAtOnce) {
  auto owner = std::make_unique<PacedSink>();
  PacedSink* sink = owner.get();
  Speaker sp(std::move(owner), {});
  const std::string text =
      "This is a long sentence about the room that nobody wants to hear to the end.";
  sp.say(text);
  sp.say("And another one after it.");
  std::this_thread::sleep_for(300ms);
  const size_t before = sink->total();
  sp.stop_all();
  ASSERT_TRUE(sp.wait_idle(5s));
  EXPECT_LE(sink->total() - before, 320u);  // at most the one 20 ms period already under way
  const auto ends = sink->ends();
  ASSERT_EQ(ends.size(), 1u);  // the first cut, the second never started
  EXPECT_EQ(ends[0].first, "drop");
  EXPECT_LT(double(sink->total()) / 16000, synthesize(text).duration_s() / 2);
}

// A device that stops taking samples (a hung Bluetooth link) until released.
class HungSink final : public AudioSink {
 public:
  int rate() const override { return 16000; }
  void write(std::span<const int16_t>) override {
    std::unique_lock l(mu);
    cv.wait_for(l, 10s, [&] { return released; });
  }
  void drop() override {}
  void drain() override {}
  void release() {
    std::lock_guard l(mu);
    released = true;
    cv.notify_all();
  }

 private:
  std::mutex mu;
  std::condition_variable cv;
  bool released = false;
};

TEST(Speaker, AHungDeviceShowsAsStalledAndIdleDoesNot) {
  auto owner = std::make_unique<HungSink>();
  HungSink* sink = owner.get();
  Speaker sp(std::move(owner), {});
  EXPECT_EQ(sp.stalled_s(), 0.0);  // idle is not stuck, however long it lasts
  sp.play(Earcon::listening);
  std::this_thread::sleep_for(600ms);
  EXPECT_GT(sp.stalled_s(), 0.4);
  sink->release();
  ASSERT_TRUE(sp.wait_idle(5s));
  EXPECT_EQ(sp.stalled_s(), 0.0);
}

TEST(Speaker, UrgentCutsNormalAndGoesFirst) {
  auto owner = std::make_unique<PacedSink>();
  PacedSink* sink = owner.get();
  Speaker sp(std::move(owner), {});
  sp.say("A long description of the pictures on the wall, one by one.");
  sp.say("Second.");
  std::this_thread::sleep_for(200ms);
  sp.play(Earcon::error, Priority::urgent);
  ASSERT_TRUE(sp.wait_idle(10s));
  const auto ends = sink->ends();
  ASSERT_EQ(ends.size(), 3u);
  EXPECT_EQ(ends[0].first, "drop");   // the long one, cut
  EXPECT_EQ(ends[1].first, "drain");  // the urgent earcon, whole
  const int earcon_periods = int((make_earcon(Earcon::error, 16000).samples.size() + 319) / 320);
  EXPECT_EQ(ends[1].second, earcon_periods);
  EXPECT_EQ(ends[2].first, "drain");  // then "Second."
}

TEST(Speaker, QueueIsBounded) {
  Speaker sp(std::make_unique<PacedSink>(), {});
  for (int i = 0; i < 40; ++i) sp.say("Item number " + std::to_string(i) + ".");
  EXPECT_GE(sp.dropped(), 20u);
  sp.stop_all();
  EXPECT_TRUE(sp.wait_idle(2s));
}

TEST(Speaker, VolumeScalesAndClamps) {
  const std::string dir = tmp_dir("volume");
  double loud = 0, quiet = 0;
  for (double v : {1.0, 0.25}) {
    {
      Speaker sp(std::make_unique<WavFileSink>(dir + "/v.wav", 16000), {}, v);
      sp.play(Earcon::scan_done);
      ASSERT_TRUE(sp.wait_idle(5s));
    }
    (v == 1.0 ? loud : quiet) = rms_dbfs(read_audio(dir + "/v.wav").samples);
  }
  EXPECT_NEAR(loud - quiet, 20 * std::log10(4.0), 0.2);
  Speaker sp(std::make_unique<PacedSink>(), {});
  sp.set_volume(100);
  EXPECT_DOUBLE_EQ(sp.volume(), 2.0);
}

TEST(Speaker, PlaysThroughAlsaFilePcm) {
  const std::string& dir = alsa_home();
  {
    Speaker sp(open_alsa_playback("default", 16000), {});
    sp.say("Door at ten o'clock.");
    ASSERT_TRUE(sp.wait_idle(10s));
  }
  // In stereo, as a headset plays it (the beacon is panned): interleaved, the same in both ears.
  const Audio played = read_audio(dir + "/played.raw");
  Audio left;
  bool same = true;
  for (size_t i = 0; i + 1 < played.samples.size(); i += 2) {
    left.samples.push_back(played.samples[i]);
    same = same && played.samples[i] == played.samples[i + 1];
  }
  EXPECT_TRUE(same);
  EXPECT_NEAR(left.duration_s(), synthesize("Door at ten o'clock.").duration_s(), 0.1);
  EXPECT_GT(rms_dbfs(left.samples), -35);
  EXPECT_THROW(open_alsa_playback("no_such_device_xyz"), hida::Error);
}

TEST(Listener, FileSourceGivesWakeThenCommand) {
  const std::string dir = tmp_dir("listen_file");
  write_wav(dir + "/in.wav", wake_and_command());
  Collector c;
  {
    Listener l([&] { return open_file_capture(dir + "/in.wav", false); }, defaults(), c.on_event(),
               c.on_status());
    ASSERT_TRUE(c.wait_end(30s));
  }
  expect_wake_then_find_chair(c);
}

TEST(Listener, AStalledCaptureShowsInItsHeartbeatAndALiveOneDoesNot) {
  // A source whose read() blocks far past its timeout (a wedged driver) until released.
  std::mutex mu;
  std::condition_variable cv;
  bool released = false;
  struct Wedged final : AudioSource {
    std::mutex& mu;
    std::condition_variable& cv;
    bool& released;
    Wedged(std::mutex& m, std::condition_variable& c, bool& r) : mu(m), cv(c), released(r) {}
    Status read(std::span<int16_t>, size_t& n, std::chrono::milliseconds) override {
      std::unique_lock l(mu);
      cv.wait_for(l, 10s, [&] { return released; });
      n = 0;
      return released ? Status::end : Status::timeout;
    }
    std::string last_fault() const override { return ""; }
  };
  Collector c;
  Listener l([&] { return std::make_unique<Wedged>(mu, cv, released); }, defaults(), c.on_event(),
             c.on_status());
  std::this_thread::sleep_for(800ms);
  EXPECT_GT(l.stalled_s(), 0.5);
  {
    std::lock_guard g(mu);
    released = true;
  }
  cv.notify_all();
  ASSERT_TRUE(c.wait_end(5s));

  const std::string dir = tmp_dir("listen_alive");
  write_wav(dir + "/in.wav", wake_and_command());
  Collector live;
  Listener paced([&] { return open_file_capture(dir + "/in.wav", true); }, defaults(),
                 live.on_event(), live.on_status());
  std::this_thread::sleep_for(800ms);
  EXPECT_LT(paced.stalled_s(), 0.3);  // a microphone delivering 20 ms chunks
}

TEST(Listener, ReconnectsWithBackoffAfterTheDeviceFails) {
  const std::string dir = tmp_dir("listen_reconnect");
  write_wav(dir + "/in.wav", wake_and_command());
  Collector c;
  std::atomic<int> opens{0};
  {
    Listener l(
        [&]() -> std::unique_ptr<AudioSource> {
          if (++opens <= 2) hida::fail("headset not there (try %d)", opens.load());
          return open_file_capture(dir + "/in.wav", false);
        },
        defaults(), c.on_event(), c.on_status(), 1.0);
    ASSERT_TRUE(c.wait_end(30s));
  }
  ASSERT_GE(c.status.size(), 4u);
  EXPECT_EQ(c.status[0].kind, ListenerStatus::Kind::fault);
  EXPECT_NE(c.status[0].detail.find("try 1"), std::string::npos);
  EXPECT_EQ(c.status[1].kind, ListenerStatus::Kind::fault);
  EXPECT_EQ(c.status[2].kind, ListenerStatus::Kind::reconnected);
  expect_wake_then_find_chair(c);
}

TEST(Listener, ButtonModeSwitchListensForACommand) {
  // Only a command, no wake: heard because the dialogue asked for a command.
  const std::string dir = tmp_dir("listen_button");
  Audio a;
  a.samples.assign(16000, 0);
  Audio s = resample(synthesize("obstacles"), kCaptureRate);
  a.samples.insert(a.samples.end(), s.samples.begin(), s.samples.end());
  a.samples.resize(a.samples.size() + 16000, 0);
  add_noise(a, 25, 8);
  write_wav(dir + "/in.wav", a);
  Collector c;
  {
    std::unique_ptr<Listener> l;
    l = std::make_unique<Listener>([&] { return open_file_capture(dir + "/in.wav", true); },
                                   defaults(), c.on_event(), c.on_status());
    l->listen_for_command();
    ASSERT_TRUE(c.wait_end(30s));
  }
  std::lock_guard g(c.mu);
  ASSERT_FALSE(c.events.empty());
  EXPECT_EQ(c.events[0].kind, Recognition::Kind::command);
  EXPECT_EQ(parse_command(c.events[0].words).kind, CommandKind::obstacles);
}

TEST(Listener, AlsaCaptureFromFilePcm) {
  const std::string& dir = alsa_home();
  const Audio a = wake_and_command();
  {
    std::ofstream raw(dir + "/in.raw", std::ios::binary);
    raw.write(reinterpret_cast<const char*>(a.samples.data()),
              std::streamsize(a.samples.size() * 2));
  }
  Collector c;
  {
    Listener l([] { return open_alsa_capture("default"); }, defaults(), c.on_event(),
               c.on_status());
    EXPECT_TRUE(c.wait_events(2, std::chrono::seconds(int(a.duration_s()) + 10)));
  }
  expect_wake_then_find_chair(c);
}

TEST(Button, MediaKeyPressesWakeAndSurviveReconnect) {
  const std::string dir = tmp_dir("button");
  const std::string fifo = dir + "/event0";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  std::mutex mu;
  std::condition_variable cv;
  int presses = 0;
  ButtonWatcher w(
      fifo,
      [&] {
        std::lock_guard l(mu);
        ++presses;
        cv.notify_all();
      },
      0.5);
  auto send = [&](std::vector<std::pair<uint16_t, int>> keys) {
    const int fd = open(fifo.c_str(), O_WRONLY);  // blocks until the watcher has it open
    ASSERT_GE(fd, 0);
    for (auto [code, value] : keys) {
      input_event ev{};
      ev.type = EV_KEY;
      ev.code = code;
      ev.value = value;
      ASSERT_EQ(write(fd, &ev, sizeof ev), ssize_t(sizeof ev));
    }
    close(fd);  // end of stream: the watcher treats it as an unplugged device
  };
  auto wait_presses = [&](int n) {
    std::unique_lock l(mu);
    return cv.wait_for(l, 5s, [&] { return presses >= n; });
  };
  // press + release of play/pause, a volume key (ignored), a KEY_MEDIA press
  send({{KEY_PLAYPAUSE, 1}, {KEY_PLAYPAUSE, 0}, {KEY_VOLUMEUP, 1}, {KEY_MEDIA, 1}, {KEY_MEDIA, 2}});
  EXPECT_TRUE(wait_presses(2));
  send({{KEY_PLAYCD, 1}});  // after the reopen
  EXPECT_TRUE(wait_presses(3));
  std::this_thread::sleep_for(100ms);
  std::lock_guard l(mu);
  EXPECT_EQ(presses, 3);
}
