// Speech out: espeak-ng synthesis to memory, generated earcons, the WAV file sink, and the
// speaker thread (a small priority queue played in 20 ms periods so barge-in is immediate).
#include <numbers>
#include <espeak-ng/speak_lib.h>
#include <fcntl.h>
#include <sndfile.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <mutex>
#include <set>
#include <thread>
#include <variant>

#include "hida/core/error.hpp"
#include "hida/core/heartbeat.hpp"
#include "hida/core/log.hpp"
#include "hida/voice/voice.hpp"

extern char** environ;

namespace hida::voice {
namespace {

uint32_t le32(const std::string& b, size_t at) {
  return uint32_t(uint8_t(b[at])) | uint32_t(uint8_t(b[at + 1])) << 8 | uint32_t(uint8_t(b[at + 2])) << 16 |
         uint32_t(uint8_t(b[at + 3])) << 24;
}
uint16_t le16(const std::string& b, size_t at) { return uint16_t(uint8_t(b[at]) | uint8_t(b[at + 1]) << 8); }

// The 16-bit mono PCM in the WAV that `espeak-ng --stdout` writes. Streamed to a pipe, its RIFF
// and data sizes are placeholders (0x7ffff000), so the data runs to the end of the bytes.
Audio parse_espeak_wav(const std::string& b) {
  if (b.size() < 12 || b.compare(0, 4, "RIFF") != 0 || b.compare(8, 4, "WAVE") != 0)
    fail("espeak-ng: its output is not a WAV file (%zu bytes)", b.size());
  Audio a;
  a.rate = 0;
  for (size_t at = 12; at + 8 <= b.size();) {
    const std::string id = b.substr(at, 4);
    const size_t size = le32(b, at + 4), body = at + 8;
    if (id == "fmt " && body + 16 <= b.size()) {
      if (le16(b, body) != 1 || le16(b, body + 2) != 1 || le16(b, body + 14) != 16)
        fail("espeak-ng: expected 16-bit mono PCM");
      a.rate = int(le32(b, body + 4));
    } else if (id == "data") {
      if (a.rate <= 0) fail("espeak-ng: WAV data before its format");
      const size_t n = std::min(size, b.size() - body) / 2;
      a.samples.resize(n);
      for (size_t i = 0; i < n; ++i) a.samples[i] = int16_t(le16(b, body + 2 * i));
      return a;
    }
    at = body + size + (size & 1);
  }
  fail("espeak-ng: its WAV output has no data");
}

}  // namespace

// espeak-ng's own voice lookup, not its program's: that falls back to a language that merely
// starts the name ("no-such-voice" speaks Norwegian) instead of failing.
void check_voice(const std::string& voice) {
  static std::mutex mu;
  static std::set<std::string> known;
  static bool initialised = false;
  std::lock_guard lock(mu);
  if (known.count(voice)) return;
  if (!initialised) {
    // Only to look voices up: nothing is synthesised in this process.
    if (espeak_Initialize(AUDIO_OUTPUT_RETRIEVAL, 0, nullptr, espeakINITIALIZE_DONT_EXIT) <= 0)
      fail("espeak-ng: cannot initialise (is espeak-ng-data installed?)");
    initialised = true;
  }
  if (espeak_SetVoiceByName(voice.c_str()) != EE_OK) fail("espeak-ng: unknown voice '%s'", voice.c_str());
  known.insert(voice);
}

// espeak-ng keeps synthesis state from one utterance to the next inside a process (measured: the
// same phrase came out 8 % longer after another voice, and never twice the same samples), so
// each utterance is synthesised by a fresh `espeak-ng --stdout`: the same text and style always
// give the same samples, whatever was said before. It costs ~10 ms of CPU per utterance.
Audio synthesize(std::string_view text, const SpeechStyle& style) {
  check_voice(style.voice);
  std::string voice = style.voice, rate = std::to_string(std::clamp(style.rate_wpm, kMinRateWpm, kMaxRateWpm)),
              pitch = std::to_string(std::clamp(style.pitch, 0, 100)), words(text);
  std::string prog = "espeak-ng", out_flag = "--stdout", v = "-v", s = "-s", p = "-p", end = "--";
  // "--": text that starts with '-' is spoken, not read as an option.
  char* argv[] = {prog.data(), out_flag.data(), v.data(), voice.data(), s.data(), rate.data(),
                  p.data(),    pitch.data(),    end.data(), words.data(), nullptr};
  int pipe_fds[2];
  // Close-on-exec: a child spawned by another thread at the same time must not hold the write
  // end open (the read below would never see the end of the file).
  if (pipe2(pipe_fds, O_CLOEXEC) != 0) fail("espeak-ng: cannot make a pipe: %s", std::strerror(errno));
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, pipe_fds[1], STDOUT_FILENO);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  const int spawned = posix_spawnp(&pid, prog.c_str(), &actions, nullptr, argv, environ);
  posix_spawn_file_actions_destroy(&actions);
  close(pipe_fds[1]);
  if (spawned != 0) {
    close(pipe_fds[0]);
    fail("espeak-ng: cannot run it (%s); is the espeak-ng package installed?", std::strerror(spawned));
  }
  std::string bytes;
  char buf[1 << 16];
  for (;;) {
    const ssize_t n = read(pipe_fds[0], buf, sizeof buf);
    if (n > 0) bytes.append(buf, size_t(n));
    else if (n == 0 || errno != EINTR) break;
  }
  close(pipe_fds[0]);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {}
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    fail("espeak-ng: synthesis failed for voice '%s' (unknown voice?)", voice.c_str());
  return parse_espeak_wav(bytes);
}

const char* earcon_name(Earcon e) {
  switch (e) {
    case Earcon::listening: return "listening";
    case Earcon::scan_start: return "scan_start";
    case Earcon::scan_done: return "scan_done";
    case Earcon::error: return "error";
  }
  return "?";
}

Audio make_earcon(Earcon e, int rate) {
  // Distinct contours a wearer learns in a day: rising = "your turn", three rising = "scanning",
  // falling = "finished", low double buzz = "something went wrong".
  struct Tone { double hz, seconds; };
  std::vector<Tone> tones;
  switch (e) {
    case Earcon::listening: tones = {{660, 0.07}, {990, 0.09}}; break;
    case Earcon::scan_start: tones = {{523, 0.08}, {659, 0.08}, {784, 0.12}}; break;
    case Earcon::scan_done: tones = {{784, 0.08}, {659, 0.08}, {523, 0.14}}; break;
    case Earcon::error: tones = {{220, 0.15}, {0, 0.05}, {220, 0.15}}; break;
  }
  Audio a;
  a.rate = rate;
  for (const Tone& t : tones) {
    const size_t n = size_t(t.seconds * rate);
    const size_t ramp = std::max<size_t>(1, size_t(0.008 * rate));  // 8 ms: no clicks
    for (size_t i = 0; i < n; ++i) {
      const double env = std::min({1.0, double(i) / ramp, double(n - 1 - i) / ramp});
      const double s = t.hz > 0 ? std::sin(2 * std::numbers::pi * t.hz * double(i) / rate) : 0.0;
      // a quieter third harmonic makes the tone carry through bone conduction
      const double h = t.hz > 0 ? 0.25 * std::sin(6 * std::numbers::pi * t.hz * double(i) / rate) : 0.0;
      a.samples.push_back(static_cast<int16_t>(std::lround(9000 * env * (s + h))));
    }
  }
  return a;
}

// ---------------------------------------------------------------------------------------------

WavFileSink::WavFileSink(const std::string& path, int rate) : path_(path), rate_(rate) {
  SF_INFO info{};
  info.samplerate = rate;
  info.channels = 1;
  info.format = SF_FORMAT_WAV | SF_FORMAT_PCM_16;
  SNDFILE* f = sf_open(path.c_str(), SFM_WRITE, &info);
  if (!f) fail("%s: cannot write: %s", path.c_str(), sf_strerror(nullptr));
  sf_command(f, SFC_SET_UPDATE_HEADER_AUTO, nullptr, SF_TRUE);  // valid after every write
  file_ = f;
}

WavFileSink::~WavFileSink() { sf_close(file_); }

void WavFileSink::write(std::span<const int16_t> s) {
  const auto n = sf_write_short(file_, s.data(), sf_count_t(s.size()));
  if (n != sf_count_t(s.size())) fail("%s: short write", path_.c_str());
}

// ---------------------------------------------------------------------------------------------

struct Speaker::Impl {
  struct Item {
    std::variant<std::string, Earcon> what;
    Priority priority;
  };
  static constexpr size_t kCapacity = 16;

  std::unique_ptr<AudioSink> sink;
  SpeechStyle style;
  mutable std::mutex mu;
  mutable std::condition_variable cv;       // queue or stop changed
  mutable std::condition_variable idle_cv;  // became idle
  std::deque<Item> queue;                   // urgent items before normal ones
  bool playing = false;
  Priority playing_priority = Priority::normal;
  bool stop = false;
  std::atomic<bool> interrupt{false};
  std::atomic<double> volume{1.0};
  std::atomic<int> rate_wpm{175};  // style.rate_wpm as set_rate() last changed it
  uint64_t dropped = 0;
  std::function<void()> on_idle;
  Heartbeat progress;  // beaten per period written while playing
  std::thread thread;

  Audio render(const Item& item) {
    if (const auto* e = std::get_if<Earcon>(&item.what)) return make_earcon(*e, sink->rate());
    SpeechStyle now = style;
    now.rate_wpm = rate_wpm.load();
    return resample(synthesize(std::get<std::string>(item.what), now), sink->rate());
  }

  void play(const Audio& a) {
    const size_t period = size_t(sink->rate() / 50);  // 20 ms
    std::vector<int16_t> buf(period);
    for (size_t i = 0; i < a.samples.size(); i += period) {
      if (interrupt.load()) {
        sink->drop();
        return;
      }
      const size_t n = std::min(period, a.samples.size() - i);
      const double g = volume.load();
      for (size_t k = 0; k < n; ++k)
        buf[k] = static_cast<int16_t>(std::clamp(std::lround(a.samples[i + k] * g), -32768L, 32767L));
      sink->write({buf.data(), n});
      progress.beat();
    }
    if (!interrupt.load()) sink->drain();
  }

  void run() {
    std::unique_lock lock(mu);
    for (;;) {
      cv.wait(lock, [&] { return stop || !queue.empty(); });
      if (stop) return;
      Item item = std::move(queue.front());
      queue.pop_front();
      playing = true;
      progress.beat();
      playing_priority = item.priority;
      interrupt = false;
      lock.unlock();
      try {
        play(render(item));
      } catch (const std::exception& e) {
        log::error("speaker: %s", e.what());
      }
      lock.lock();
      playing = false;
      if (queue.empty()) {
        idle_cv.notify_all();
        if (on_idle) {
          auto cb = on_idle;
          lock.unlock();
          cb();
          lock.lock();
        }
      }
    }
  }

  void push(Item item) {
    std::lock_guard lock(mu);
    if (queue.size() >= kCapacity) {
      // Drop the newest normal item (or the newest of all): a backlog is stale anyway.
      auto victim = std::find_if(queue.rbegin(), queue.rend(),
                                 [](const Item& i) { return i.priority == Priority::normal; });
      queue.erase(victim != queue.rend() ? std::next(victim).base() : std::prev(queue.end()));
      ++dropped;
    }
    if (item.priority == Priority::urgent) {
      auto pos = std::find_if(queue.begin(), queue.end(),
                              [](const Item& i) { return i.priority == Priority::normal; });
      queue.insert(pos, std::move(item));
      // An obstacle warning must not wait for a sentence about a picture frame to finish.
      if (playing && playing_priority == Priority::normal) interrupt = true;
    } else {
      queue.push_back(std::move(item));
    }
    cv.notify_all();
  }
};

Speaker::Speaker(std::unique_ptr<AudioSink> sink, SpeechStyle style, double volume)
    : impl_(std::make_unique<Impl>()) {
  if (!sink) fail("speaker: no audio sink");
  impl_->sink = std::move(sink);
  impl_->style = std::move(style);
  impl_->rate_wpm = std::clamp(impl_->style.rate_wpm, kMinRateWpm, kMaxRateWpm);
  set_volume(volume);
  impl_->thread = std::thread([this] { impl_->run(); });
}

Speaker::~Speaker() {
  {
    std::lock_guard lock(impl_->mu);
    impl_->stop = true;
    impl_->interrupt = true;
    impl_->cv.notify_all();
  }
  impl_->thread.join();
}

void Speaker::say(std::string text, Priority p) { impl_->push({std::move(text), p}); }
void Speaker::play(Earcon e, Priority p) { impl_->push({e, p}); }

void Speaker::stop_all() {
  std::lock_guard lock(impl_->mu);
  impl_->queue.clear();
  if (impl_->playing) impl_->interrupt = true;
}

void Speaker::set_volume(double v) { impl_->volume = std::clamp(v, 0.05, 2.0); }
double Speaker::volume() const { return impl_->volume.load(); }
void Speaker::set_rate(int wpm) { impl_->rate_wpm = std::clamp(wpm, kMinRateWpm, kMaxRateWpm); }
int Speaker::rate() const { return impl_->rate_wpm.load(); }

void Speaker::set_on_idle(std::function<void()> f) {
  std::lock_guard lock(impl_->mu);
  impl_->on_idle = std::move(f);
}

bool Speaker::idle() const {
  std::lock_guard lock(impl_->mu);
  return !impl_->playing && impl_->queue.empty();
}

bool Speaker::wait_idle(std::chrono::milliseconds timeout) const {
  std::unique_lock lock(impl_->mu);
  return impl_->idle_cv.wait_for(lock, timeout, [&] { return !impl_->playing && impl_->queue.empty(); });
}

double Speaker::stalled_s() const {
  std::lock_guard lock(impl_->mu);
  return impl_->playing ? impl_->progress.age_s() : 0.0;
}

uint64_t Speaker::dropped() const {
  std::lock_guard lock(impl_->mu);
  return impl_->dropped;
}

}  // namespace hida::voice
