// Speech out: espeak-ng synthesis to memory, generated earcons, the WAV file sink, and the
// speaker thread (a small priority queue played in 20 ms periods so barge-in is immediate).
#include <espeak-ng/speak_lib.h>
#include <sndfile.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>
#include <variant>

#include "hida/core/error.hpp"
#include "hida/core/heartbeat.hpp"
#include "hida/core/log.hpp"
#include "hida/voice/voice.hpp"

namespace hida::voice {
namespace {

std::mutex& espeak_mutex() {
  static std::mutex m;
  return m;
}

int espeak_rate = 0;  // guarded by espeak_mutex; 0 = not initialised

int collect_samples(short* wav, int n, espeak_EVENT* events) {
  if (wav && n > 0) {
    auto* out = static_cast<std::vector<int16_t>*>(events->user_data);
    out->insert(out->end(), wav, wav + n);
  }
  return 0;  // keep synthesising
}

}  // namespace

Audio synthesize(std::string_view text, const SpeechStyle& style) {
  std::lock_guard lock(espeak_mutex());
  if (espeak_rate == 0) {
    espeak_rate = espeak_Initialize(AUDIO_OUTPUT_SYNCHRONOUS, 0, nullptr, 0);
    if (espeak_rate <= 0) {
      espeak_rate = 0;
      fail("espeak-ng: cannot initialise (is espeak-ng-data installed?)");
    }
    espeak_SetSynthCallback(collect_samples);
  }
  if (espeak_SetVoiceByName(style.voice.c_str()) != EE_OK) fail("espeak-ng: unknown voice '%s'", style.voice.c_str());
  espeak_SetParameter(espeakRATE, std::clamp(style.rate_wpm, 80, 450), 0);
  espeak_SetParameter(espeakPITCH, std::clamp(style.pitch, 0, 100), 0);
  Audio a;
  a.rate = espeak_rate;
  const std::string t(text);
  if (espeak_Synth(t.c_str(), t.size() + 1, 0, POS_CHARACTER, 0, espeakCHARS_UTF8, nullptr,
                   &a.samples) != EE_OK)
    fail("espeak-ng: synthesis failed for '%s'", t.c_str());
  return a;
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
      const double s = t.hz > 0 ? std::sin(2 * M_PI * t.hz * double(i) / rate) : 0.0;
      // a quieter third harmonic makes the tone carry through bone conduction
      const double h = t.hz > 0 ? 0.25 * std::sin(6 * M_PI * t.hz * double(i) / rate) : 0.0;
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
  uint64_t dropped = 0;
  std::function<void()> on_idle;
  Heartbeat progress;  // beaten per period written while playing
  std::thread thread;

  Audio render(const Item& item) {
    if (const auto* e = std::get_if<Earcon>(&item.what)) return make_earcon(*e, sink->rate());
    return resample(synthesize(std::get<std::string>(item.what), style), sink->rate());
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
