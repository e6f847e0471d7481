// Audio in and the headset button: the file source, the listener (audio-in) thread and the
// button thread. Both threads reopen a lost device with doubling back-off and wait on a
// condition variable, so stopping them is immediate and nothing spins.
#include <fcntl.h>
#include <linux/input.h>
#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <thread>

#include "hida/core/error.hpp"
#include "hida/core/heartbeat.hpp"
#include "hida/core/log.hpp"
#include "hida/voice/voice.hpp"

namespace hida::voice {
namespace {

using Clock = std::chrono::steady_clock;

class FileCapture final : public AudioSource {
 public:
  FileCapture(const std::string& path, bool realtime)
      : audio_(resample(read_audio(path), kCaptureRate)),
        realtime_(realtime),
        start_(Clock::now()) {}

  Status read(std::span<int16_t> out, size_t& n, std::chrono::milliseconds timeout) override {
    n = 0;
    if (pos_ >= audio_.samples.size()) return Status::end;
    if (realtime_) {
      const auto due =
          start_ + std::chrono::microseconds(int64_t(pos_ + out.size()) * 1000000 / kCaptureRate);
      if (due - Clock::now() > timeout) {
        std::this_thread::sleep_for(timeout);
        return Status::timeout;
      }
      std::this_thread::sleep_until(due);
    }
    n = std::min(out.size(), audio_.samples.size() - pos_);
    std::copy_n(audio_.samples.begin() + long(pos_), n, out.begin());
    pos_ += n;
    return Status::ok;
  }
  std::string last_fault() const override { return {}; }

 private:
  Audio audio_;
  bool realtime_;
  Clock::time_point start_;
  size_t pos_ = 0;
};

// Shared by both threads: a stop flag with an interruptible sleep.
struct StopToken {
  std::mutex mu;
  std::condition_variable cv;
  bool stop = false;
  // Returns false when stopped during the wait.
  bool sleep(double seconds) {
    std::unique_lock lock(mu);
    return !cv.wait_for(lock, std::chrono::duration<double>(seconds), [&] { return stop; });
  }
  bool stopped() {
    std::lock_guard lock(mu);
    return stop;
  }
  void request() {
    std::lock_guard lock(mu);
    stop = true;
    cv.notify_all();
  }
};

constexpr double kFirstBackoffS = 0.2;

}  // namespace

std::unique_ptr<AudioSource> open_file_capture(const std::string& path, bool realtime) {
  return std::make_unique<FileCapture>(path, realtime);
}

// ---------------------------------------------------------------------------------------------

struct Listener::Impl {
  Opener open;
  Recognizer recognizer;
  std::function<void(const Recognition&)> on_recognition;
  std::function<void(const ListenerStatus&)> on_status;
  double reconnect_max_s;
  StopToken token;
  // Mode requests from the main thread, applied by the audio-in thread before its next chunk.
  std::atomic<int> requested_mode{-1};
  Heartbeat alive;
  std::thread thread;

  Impl(Opener o, const RecognizerOptions& c, std::function<void(const Recognition&)> r,
       std::function<void(const ListenerStatus&)> s, double max_s)
      : open(std::move(o)),
        recognizer(c),
        on_recognition(std::move(r)),
        on_status(std::move(s)),
        reconnect_max_s(max_s) {}

  void report(ListenerStatus::Kind kind, std::string detail) {
    if (on_status) on_status({kind, std::move(detail)});
  }

  void run() {
    // 20 ms chunks: the wake word is acted on within a chunk of being detected.
    std::vector<int16_t> buf(kCaptureRate / 50);
    double backoff = kFirstBackoffS;
    bool was_lost = false;
    while (!token.stopped()) {
      alive.beat();
      std::unique_ptr<AudioSource> source;
      try {
        source = open();
      } catch (const std::exception& e) { report(ListenerStatus::Kind::fault, e.what()); }
      if (!source) {
        was_lost = true;
        if (!token.sleep(backoff)) return;
        backoff = std::min(backoff * 2, reconnect_max_s);
        continue;
      }
      if (was_lost) report(ListenerStatus::Kind::reconnected, "");
      was_lost = false;
      backoff = kFirstBackoffS;
      auto last_audio = Clock::now();
      while (!token.stopped()) {
        alive.beat();
        if (int m = requested_mode.exchange(-1); m >= 0) recognizer.set_mode(Recognizer::Mode(m));
        size_t n = 0;
        const AudioSource::Status st = source->read(buf, n, std::chrono::milliseconds(200));
        if (st == AudioSource::Status::ok) {
          last_audio = Clock::now();
          for (const Recognition& r : recognizer.feed({buf.data(), n})) on_recognition(r);
          continue;
        }
        if (st == AudioSource::Status::end) {
          for (const Recognition& r : recognizer.finish()) on_recognition(r);
          report(ListenerStatus::Kind::end, "");
          return;
        }
        // A microphone that stays silent for 2 s (no samples at all) has gone away.
        if (st == AudioSource::Status::timeout &&
            Clock::now() - last_audio < std::chrono::seconds(2))
          continue;
        report(ListenerStatus::Kind::fault,
               st == AudioSource::Status::fault ? source->last_fault() : "capture stalled for 2 s");
        was_lost = true;
        break;
      }
      source.reset();
      if (!token.sleep(backoff)) return;
    }
  }
};

Listener::Listener(Opener open, const RecognizerOptions& config,
                   std::function<void(const Recognition&)> on_recognition,
                   std::function<void(const ListenerStatus&)> on_status, double reconnect_max_s)
    : impl_(std::make_unique<Impl>(std::move(open), config, std::move(on_recognition),
                                   std::move(on_status), reconnect_max_s)) {
  impl_->thread = std::thread([this] { impl_->run(); });
}

Listener::~Listener() {
  impl_->token.request();
  impl_->thread.join();
}

void Listener::listen_for_command() { impl_->requested_mode = int(Recognizer::Mode::command); }
void Listener::listen_for_wake() { impl_->requested_mode = int(Recognizer::Mode::wake); }
void Listener::listen_for_answer() { impl_->requested_mode = int(Recognizer::Mode::answer); }
double Listener::stalled_s() const { return impl_->alive.age_s(); }

// ---------------------------------------------------------------------------------------------

struct ButtonWatcher::Impl {
  std::string device;
  std::function<void()> on_press;
  double reconnect_max_s;
  StopToken token;
  std::thread thread;

  static bool is_media_key(uint16_t code) {
    return code == KEY_PLAYPAUSE || code == KEY_PLAYCD || code == KEY_PAUSECD || code == KEY_MEDIA;
  }

  // Reads events until the device goes away (returns) or stop is requested.
  void watch(int fd) {
    input_event ev[16];
    while (!token.stopped()) {
      pollfd p{fd, POLLIN, 0};
      const int r = poll(&p, 1, 200);
      if (r < 0 && errno != EINTR) return;
      if (r <= 0) continue;
      const ssize_t got = ::read(fd, ev, sizeof ev);
      if (got < 0 && (errno == EAGAIN || errno == EINTR)) continue;
      if (got <= 0) return;  // ENODEV (unplugged) or end of a pipe
      for (size_t i = 0; i < size_t(got) / sizeof(input_event); ++i)
        if (ev[i].type == EV_KEY && ev[i].value == 1 && is_media_key(ev[i].code)) on_press();
    }
  }

  void run() {
    double backoff = kFirstBackoffS;
    while (!token.stopped()) {
      const int fd = ::open(device.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
      if (fd >= 0) {
        backoff = kFirstBackoffS;
        watch(fd);
        ::close(fd);
      } else {
        log::debug("button %s: %s", device.c_str(), std::strerror(errno));
      }
      if (!token.sleep(backoff)) return;
      backoff = std::min(backoff * 2, reconnect_max_s);
    }
  }
};

ButtonWatcher::ButtonWatcher(std::string device, std::function<void()> on_press,
                             double reconnect_max_s)
    : impl_(std::make_unique<Impl>()) {
  impl_->device = std::move(device);
  impl_->on_press = std::move(on_press);
  impl_->reconnect_max_s = reconnect_max_s;
  impl_->thread = std::thread([this] { impl_->run(); });
}

ButtonWatcher::~ButtonWatcher() {
  impl_->token.request();
  impl_->thread.join();
}

}  // namespace hida::voice
