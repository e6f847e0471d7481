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
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <filesystem>
#include <sstream>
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
  return uint32_t(uint8_t(b[at])) | uint32_t(uint8_t(b[at + 1])) << 8 |
         uint32_t(uint8_t(b[at + 2])) << 16 | uint32_t(uint8_t(b[at + 3])) << 24;
}
uint16_t le16(const std::string& b, size_t at) {
  return uint16_t(uint8_t(b[at]) | uint8_t(b[at + 1]) << 8);
}

// The 16-bit mono PCM of a WAV written to a pipe. Streamed, its RIFF and data sizes are
// placeholders (espeak-ng: 0x7ffff000; festival: 0, it cannot seek back), so the data runs to
// the end of the bytes whenever the size says more or nothing.
Audio parse_piped_wav(const std::string& b, const char* engine) {
  if (b.size() < 12 || b.compare(0, 4, "RIFF") != 0 || b.compare(8, 4, "WAVE") != 0)
    fail("%s: its output is not a WAV file (%zu bytes)", engine, b.size());
  Audio a;
  a.rate = 0;
  for (size_t at = 12; at + 8 <= b.size();) {
    const std::string id = b.substr(at, 4);
    const size_t size = le32(b, at + 4), body = at + 8;
    if (id == "fmt " && body + 16 <= b.size()) {
      if (le16(b, body) != 1 || le16(b, body + 2) != 1 || le16(b, body + 14) != 16)
        fail("%s: expected 16-bit mono PCM", engine);
      a.rate = int(le32(b, body + 4));
    } else if (id == "data") {
      if (a.rate <= 0) fail("%s: WAV data before its format", engine);
      const size_t n = (size == 0 ? b.size() - body : std::min(size, b.size() - body)) / 2;
      a.samples.resize(n);
      for (size_t i = 0; i < n; ++i) a.samples[i] = int16_t(le16(b, body + 2 * i));
      return a;
    }
    at = body + size + (size & 1);
  }
  fail("%s: its WAV output has no data", engine);
}

// Runs `argv` with `input` on its standard input and returns its standard output. Throws
// hida::Error when it cannot run or exits with an error.
std::string run_program(std::vector<std::string> argv, const std::string& input) {
  std::vector<char*> args;
  for (std::string& a : argv) args.push_back(a.data());
  args.push_back(nullptr);
  int out_fds[2], in_fds[2];
  // Close-on-exec: a child spawned by another thread at the same time must not hold a write
  // end open (the read below would never see the end of the file).
  if (pipe2(out_fds, O_CLOEXEC) != 0)
    fail("%s: cannot make a pipe: %s", argv[0].c_str(), std::strerror(errno));
  if (pipe2(in_fds, O_CLOEXEC) != 0) {
    close(out_fds[0]);
    close(out_fds[1]);
    fail("%s: cannot make a pipe: %s", argv[0].c_str(), std::strerror(errno));
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, out_fds[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, in_fds[0], STDIN_FILENO);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  const int spawned = posix_spawnp(&pid, argv[0].c_str(), &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  close(out_fds[1]);
  close(in_fds[0]);
  if (spawned != 0) {
    close(out_fds[0]);
    close(in_fds[1]);
    fail("%s: cannot run it (%s); is its package installed?", argv[0].c_str(),
         std::strerror(spawned));
  }
  // Text for one utterance fits the pipe's buffer, so writing it all before reading cannot
  // deadlock against a program that starts writing only after its input ends.
  for (size_t done = 0; done < input.size();) {
    const ssize_t n = write(in_fds[1], input.data() + done, input.size() - done);
    if (n > 0) done += size_t(n);
    else if (errno != EINTR) break;
  }
  close(in_fds[1]);
  std::string bytes;
  char buf[1 << 16];
  for (;;) {
    const ssize_t n = read(out_fds[0], buf, sizeof buf);
    if (n > 0) bytes.append(buf, size_t(n));
    else if (n == 0 || errno != EINTR) break;
  }
  close(out_fds[0]);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {}
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) fail("%s: it failed", argv[0].c_str());
  return bytes;
}

// Which synthesiser a SpeechStyle::voice names, and its voice there.
struct VoiceName {
  enum class Engine { espeak, flite, festival } engine;
  std::string voice;
};
VoiceName parse_voice(const std::string& v) {
  if (v.starts_with("flite:")) return {VoiceName::Engine::flite, v.substr(6)};
  if (v.starts_with("festival:")) return {VoiceName::Engine::festival, v.substr(9)};
  return {VoiceName::Engine::espeak, v};
}

}  // namespace

// espeak-ng's own voice lookup, not its program's: that falls back to a language that merely
// starts the name ("no-such-voice" speaks Norwegian) instead of failing. flite's and festival's
// voices are looked up in what the installed packages list.
void check_voice(const std::string& name) {
  static std::mutex mu;
  static std::set<std::string> known;
  static bool initialised = false;
  std::lock_guard lock(mu);
  if (known.count(name)) return;
  const VoiceName v = parse_voice(name);
  switch (v.engine) {
    case VoiceName::Engine::espeak:
      if (!initialised) {
        // Only to look voices up: nothing is synthesised in this process.
        if (espeak_Initialize(AUDIO_OUTPUT_RETRIEVAL, 0, nullptr, espeakINITIALIZE_DONT_EXIT) <= 0)
          fail("espeak-ng: cannot initialise (is espeak-ng-data installed?)");
        initialised = true;
      }
      if (espeak_SetVoiceByName(v.voice.c_str()) != EE_OK)
        fail("espeak-ng: unknown voice '%s'", v.voice.c_str());
      break;
    case VoiceName::Engine::flite: {
      // "Voices available: kal awb_time kal16 awb rms slt"
      std::istringstream list(run_program({"flite", "-lv"}, ""));
      bool found = false;
      for (std::string w; list >> w;) found = found || w == v.voice;
      if (!found) fail("flite: unknown voice '%s' (flite -lv lists them)", v.voice.c_str());
      break;
    }
    case VoiceName::Engine::festival: {
      bool found = false;
      std::error_code ec;
      for (const auto& lang : std::filesystem::directory_iterator("/usr/share/festival/voices", ec))
        found = found || std::filesystem::is_directory(lang.path() / v.voice, ec);
      if (!found)
        fail("festival: unknown voice '%s' (none under /usr/share/festival/voices)",
             v.voice.c_str());
      break;
    }
  }
  known.insert(name);
}

// Each utterance is synthesised by a fresh process: espeak-ng keeps synthesis state from one
// utterance to the next inside a process (measured: the same phrase came out 8 % longer after
// another voice, and never twice the same samples), so the same text and style always give the
// same samples, whatever was said before. espeak-ng costs ~10 ms of CPU per utterance; flite
// and festival (voices for `hida bench voice`) more.
Audio synthesize(std::string_view text, const SpeechStyle& style) {
  check_voice(style.voice);
  const VoiceName v = parse_voice(style.voice);
  const int wpm = std::clamp(style.rate_wpm, kMinRateWpm, kMaxRateWpm);
  // flite and festival have no rate in words per minute: their durations are stretched from
  // their own pace, taken as 175 wpm (espeak-ng's default).
  const std::string stretch = strprintf("%.3f", 175.0 / wpm);
  std::string words(text);
  switch (v.engine) {
    case VoiceName::Engine::espeak:
      // "--": text that starts with '-' is spoken, not read as an option.
      return parse_piped_wav(
          run_program({"espeak-ng", "--stdout", "-v", v.voice, "-s", std::to_string(wpm), "-p",
                       std::to_string(std::clamp(style.pitch, 0, 100)), "--", words},
                      ""),
          "espeak-ng");
    case VoiceName::Engine::flite:
      return parse_piped_wav(
          run_program({"flite", "-voice", v.voice, "--setf", "duration_stretch=" + stretch, "-o",
                       "/dev/stdout", "-t", words},
                      ""),
          "flite");
    case VoiceName::Engine::festival: {
      // The text goes in on standard input, so nothing in it is read as Scheme.
      const std::string setup =
          "(begin (voice_" + v.voice + ") (Parameter.set 'Duration_Stretch " + stretch + "))";
      return parse_piped_wav(run_program({"text2wave", "-eval", setup, "-o", "/dev/stdout"}, words),
                             "festival");
    }
  }
  fail("synthesize: unknown engine");
}

const char* earcon_name(Earcon e) {
  switch (e) {
    case Earcon::listening: return "listening";
    case Earcon::scan_start: return "scan_start";
    case Earcon::scan_done: return "scan_done";
    case Earcon::error: return "error";
    case Earcon::more: return "more";
    case Earcon::beacon: return "beacon";
  }
  return "?";
}

Audio make_earcon(Earcon e, int rate) {
  // Distinct contours a wearer learns in a day: rising = "your turn", three rising = "scanning",
  // falling = "finished", low double buzz = "something went wrong", two short high ticks after an
  // answer = "more holds the rest".
  struct Tone {
    double hz, seconds;
  };
  std::vector<Tone> tones;
  switch (e) {
    case Earcon::listening: tones = {{660, 0.07}, {990, 0.09}}; break;
    case Earcon::scan_start: tones = {{523, 0.08}, {659, 0.08}, {784, 0.12}}; break;
    case Earcon::scan_done: tones = {{784, 0.08}, {659, 0.08}, {523, 0.14}}; break;
    case Earcon::error: tones = {{220, 0.15}, {0, 0.05}, {220, 0.15}}; break;
    case Earcon::more: tones = {{0, 0.06}, {1175, 0.05}, {0, 0.04}, {1175, 0.05}}; break;
    case Earcon::beacon: tones = {{1568, 0.03}}; break;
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
      const double h =
          t.hz > 0 ? 0.25 * std::sin(6 * std::numbers::pi * t.hz * double(i) / rate) : 0.0;
      a.samples.push_back(static_cast<int16_t>(std::lround(9000 * env * (s + h))));
    }
  }
  return a;
}

// ---------------------------------------------------------------------------------------------

WavFileSink::WavFileSink(const std::string& path, int rate, int channels)
    : path_(path), rate_(rate), channels_(std::clamp(channels, 1, 2)) {
  SF_INFO info{};
  info.samplerate = rate;
  info.channels = channels_;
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
  using Clock = std::chrono::steady_clock;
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
  // The beacon (guarded by mu): off when interval_s is 0.
  double beacon_pan = 0, beacon_interval_s = 0;
  Clock::time_point next_tick{};
  std::atomic<uint64_t> ticks{0};
  std::function<void()> on_idle;
  Heartbeat progress;  // beaten per period written while playing
  std::thread thread;

  Audio render(const Item& item) {
    if (const auto* e = std::get_if<Earcon>(&item.what)) return make_earcon(*e, sink->rate());
    SpeechStyle now = style;
    now.rate_wpm = rate_wpm.load();
    return resample(synthesize(std::get<std::string>(item.what), now), sink->rate());
  }

  // Mono `a` on the sink, 20 ms at a time (so barge-in is quick). On a stereo sink each channel
  // has its gain: 1 and 1 for speech, a constant-power pan for the beacon.
  void play(const Audio& a, double left = 1.0, double right = 1.0) {
    const size_t period = size_t(sink->rate() / 50);  // 20 ms
    const size_t channels = sink->channels() == 2 ? 2 : 1;
    std::vector<int16_t> buf(period * channels);
    auto sample = [](double v) {
      return static_cast<int16_t>(std::clamp(std::lround(v), -32768L, 32767L));
    };
    for (size_t i = 0; i < a.samples.size(); i += period) {
      if (interrupt.load()) {
        sink->drop();
        return;
      }
      const size_t n = std::min(period, a.samples.size() - i);
      const double g = volume.load();
      for (size_t k = 0; k < n; ++k) {
        const double v = a.samples[i + k] * g;
        if (channels == 1) {
          buf[k] = sample(v * std::max(left, right));
        } else {
          buf[2 * k] = sample(v * left);
          buf[2 * k + 1] = sample(v * right);
        }
      }
      sink->write({buf.data(), n * channels});
      progress.beat();
    }
    if (!interrupt.load()) sink->drain();
  }

  // One beacon tick at the current pan (called with mu held; plays with it released).
  void tick(std::unique_lock<std::mutex>& lock) {
    const double angle = (std::clamp(beacon_pan, -1.0, 1.0) + 1) * std::numbers::pi / 4;
    next_tick = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                   std::chrono::duration<double>(beacon_interval_s));
    interrupt = false;
    lock.unlock();
    try {
      play(make_earcon(Earcon::beacon, sink->rate()), std::cos(angle), std::sin(angle));
    } catch (const std::exception& e) { log::error("speaker: %s", e.what()); }
    lock.lock();
    ++ticks;
  }

  void run() {
    std::unique_lock lock(mu);
    for (;;) {
      // Until something is queued or the beacon changes; with a beacon, also until its next tick.
      if (beacon_interval_s > 0)
        cv.wait_until(lock, next_tick,
                      [&] { return stop || !queue.empty() || beacon_interval_s == 0; });
      else cv.wait(lock, [&] { return stop || !queue.empty() || beacon_interval_s > 0; });
      if (stop) return;
      if (queue.empty()) {
        if (beacon_interval_s > 0 && Clock::now() >= next_tick) tick(lock);
        continue;
      }
      Item item = std::move(queue.front());
      queue.pop_front();
      playing = true;
      progress.beat();
      playing_priority = item.priority;
      interrupt = false;
      lock.unlock();
      try {
        play(render(item));
      } catch (const std::exception& e) { log::error("speaker: %s", e.what()); }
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

void Speaker::set_beacon(double pan, double interval_s) {
  std::lock_guard lock(impl_->mu);
  if (impl_->beacon_interval_s == 0) impl_->next_tick = Impl::Clock::now();  // the first at once
  impl_->beacon_pan = std::isfinite(pan) ? pan : 0.0;
  impl_->beacon_interval_s = std::isfinite(interval_s) ? std::max(interval_s, 0.1) : 1.0;
  impl_->cv.notify_all();
}

void Speaker::stop_beacon() {
  std::lock_guard lock(impl_->mu);
  impl_->beacon_interval_s = 0;
  impl_->cv.notify_all();
}

uint64_t Speaker::beacon_ticks() const { return impl_->ticks.load(); }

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
  return impl_->idle_cv.wait_for(lock, timeout,
                                 [&] { return !impl_->playing && impl_->queue.empty(); });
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
