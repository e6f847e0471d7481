// `hida bench voice`: recognition rates, false accepts, latency and speed of the voice path.
//
// Speech comes from Debian's English synthesisers (espeak-ng, flite, festival) in several voices
// and speeds, with white noise, babble (the shared LibriVox reader four times over) or a fan at
// --snr dB, so the figures are for synthetic voices (a floor check, not field accuracy); the real CMU Sphinx
// recordings in shared/data/speech_cmusphinx are the real-voice checks. `--sweep` measures
// candidate wake phrases x thresholds (how the default in config/hida.yaml was chosen).
#include <CLI/CLI.hpp>
#include <time.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <numeric>
#include <optional>
#include <random>
#include <thread>

#include "hida/core/cli.hpp"
#include "hida/config/config.hpp"
#include "hida/core/error.hpp"
#include "hida/voice/voice.hpp"
#include "hida/wording/wording.hpp"
#include "voice/bench_voice_inputs.hpp"

namespace {

using namespace hida::voice;
using namespace hida::voice::bench;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

size_t g_max_misses = 12;  // command misses printed

double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

// Runs fn(i) for i in [0, n) on `threads` workers; fn gets its worker index too.
template <typename F>
void parallel_for(int n, int threads, F fn) {
  std::atomic<int> next{0};
  std::vector<std::thread> pool;
  for (int w = 0; w < threads; ++w)
    pool.emplace_back([&, w] {
      for (int i; (i = next.fetch_add(1)) < n;) fn(i, w);
    });
  for (auto& t : pool) t.join();
}

void feed_all(Recognizer& rec, const Audio& a, std::vector<Recognition>& out) {
  const size_t chunk = kCaptureRate / 50;
  for (size_t i = 0; i < a.samples.size(); i += chunk) {
    auto r = rec.feed({a.samples.data() + i, std::min(chunk, a.samples.size() - i)});
    out.insert(out.end(), r.begin(), r.end());
  }
}

struct Heard {
  std::string words;  // empty: no command
  double margin = 0;
};

// First command the recogniser hears in `a` when told to listen for one (or, in answer mode,
// for a command, "yes" or "no").
Heard recognise_command(Recognizer& rec, const Audio& a,
                        Recognizer::Mode mode = Recognizer::Mode::command) {
  rec.set_mode(mode);
  std::vector<Recognition> events;
  feed_all(rec, a, events);
  auto tail = rec.finish();
  events.insert(events.end(), tail.begin(), tail.end());
  rec.set_mode(Recognizer::Mode::wake);
  for (const auto& e : events)
    if (e.kind == Recognition::Kind::command) return {e.words, e.margin};
  return {};
}

// The wake check score of every wake in `a` (one stream).
std::vector<double> wake_checks(const Audio& a, RecognizerOptions rc, double* cpu_s = nullptr) {
  Recognizer rec(rc);
  const double c0 = thread_cpu_s();
  std::vector<double> checks;
  const size_t chunk = kCaptureRate / 50;
  for (size_t i = 0; i < a.samples.size(); i += chunk)
    for (const auto& r : rec.feed({a.samples.data() + i, std::min(chunk, a.samples.size() - i)}))
      if (r.kind == Recognition::Kind::wake) {
        checks.push_back(r.check);
        rec.set_mode(
            Recognizer::Mode::wake);  // count every false accept, none hidden by a command wait
      }
  if (cpu_s) *cpu_s = thread_cpu_s() - c0;
  return checks;
}

// Per clip, the best wake check score of the wakes inside it (none: not detected), on one
// recogniser in stream order.
std::vector<std::optional<double>> detect_wakes(const std::vector<WakeClip>& clips,
                                                const RecognizerOptions& rc) {
  Recognizer rec(rc);
  std::vector<std::optional<double>> best;
  for (const WakeClip& c : clips) {
    rec.set_mode(Recognizer::Mode::wake);
    std::vector<Recognition> ev;
    feed_all(rec, c.audio, ev);
    std::optional<double> b;
    for (const auto& r : ev)
      if (r.kind == Recognition::Kind::wake) b = std::max(b.value_or(r.check), r.check);
    best.push_back(b);
  }
  return best;
}

// How many wakes (or clips' best wakes) pass a wake check at `threshold`.
int passing(const std::vector<double>& checks, double threshold) {
  return int(std::count_if(checks.begin(), checks.end(), [&](double c) { return c >= threshold; }));
}
int passing(const std::vector<std::optional<double>>& checks, double threshold) {
  return int(
      std::count_if(checks.begin(), checks.end(), [&](auto c) { return c && *c >= threshold; }));
}

// A sink that notes when its first samples arrive (the earcon reaching the device).
class TimingSink final : public AudioSink {
 public:
  int rate() const override { return kCaptureRate; }
  void write(std::span<const int16_t>) override {
    std::lock_guard lock(mu);
    if (!first) first = Clock::now();
  }
  void drop() override {}
  void drain() override {}
  std::optional<Clock::time_point> take() {
    std::lock_guard lock(mu);
    auto f = first;
    first.reset();
    return f;
  }

 private:
  std::mutex mu;
  std::optional<Clock::time_point> first;
};

// One phrase said in one variant, and what was heard.
struct Trial {
  size_t phrase, variant;
  UserCommand heard;
  double margin;
};

struct CommandRates {
  std::vector<int> correct;  // per phrase, of the variants
  size_t variants = 0;
  double cpu_s = 0, audio_s = 0;
  std::vector<Trial> trials;
  size_t worst() const {
    return size_t(std::min_element(correct.begin(), correct.end()) - correct.begin());
  }
  // The goal: every phrase recognised in 95 % of the variants.
  bool under_goal(size_t phrase) const { return correct[phrase] < 0.95 * double(variants); }
  double overall_percent() const {
    return 100.0 * std::accumulate(correct.begin(), correct.end(), 0.0) /
           double(correct.size() * variants);
  }
};

// Every phrase in every variant through recognise_command, on `threads` recognisers.
CommandRates measure_commands(const std::vector<std::string>& phrases,
                              const std::vector<Variant>& variants, const RecognizerOptions& rc,
                              const Noise& snr, int threads, bool print_misses) {
  CommandRates r{std::vector<int>(phrases.size(), 0), variants.size(), 0, 0, {}};
  std::vector<std::unique_ptr<Recognizer>> recs;
  for (int w = 0; w < threads; ++w) recs.push_back(std::make_unique<Recognizer>(rc));
  std::mutex mu;
  std::vector<std::string> misses;
  parallel_for(int(phrases.size() * variants.size()), threads, [&](int i, int w) {
    const size_t p = size_t(i) / variants.size(), v = size_t(i) % variants.size();
    const Audio a = render(phrases[p], variants[v], snr, 0.5, 0.8);
    const double c0 = thread_cpu_s();
    const Heard h = recognise_command(*recs[size_t(w)], a);
    const std::string& heard = h.words;
    const double cpu = thread_cpu_s() - c0;
    std::lock_guard lock(mu);
    r.cpu_s += cpu;
    r.audio_s += a.duration_s();
    r.trials.push_back({p, v, parse_command(heard), h.margin});
    if (parse_command(heard) == parse_command(phrases[p])) {
      ++r.correct[p];
    } else if (misses.size() < g_max_misses) {
      misses.push_back(phrases[p] + " [" + variants[v].style.voice + " " +
                       std::to_string(variants[v].style.rate_wpm) + "] -> '" + heard + "'");
    }
  });
  if (print_misses)
    for (const auto& m : misses) std::printf("  miss: %s\n", m.c_str());
  std::sort(r.trials.begin(), r.trials.end(), [](const Trial& a, const Trial& b) {
    return std::tie(a.phrase, a.variant) < std::tie(b.phrase, b.variant);
  });
  return r;
}

// "Stop" and "cancel" said while HIDA speaks (its help, the longest thing it says). Its voice
// reaches the microphone 5 ms late at the level of the wearer's speech, with a 2 ms tail: a
// bone-conduction headset beside the microphone. The variant's noise is on top. Heard without
// and with the echo canceller, which is given what HIDA played as its reference; the wearer
// speaks 1.5 s into HIDA's sentence, so the canceller has had that long to adapt.
struct BargeIn {
  int trials = 0, heard_silent = 0, heard_raw = 0, heard_cancelled = 0;  // silent: no echo
  double percent(int n) const { return trials ? 100.0 * n / trials : 0; }
};

BargeIn measure_barge_in(const std::vector<Variant>& variants, const RecognizerOptions& rc,
                         const Noise& snr, int threads) {
  const Variant hida_voice{SpeechStyle{}, 1, NoiseKind::white};
  const Audio hida =
      render(hida::wording::help(rc.wake_phrase), hida_voice, Noise{kNearCleanSnrDb, {}}, 0, 0);
  const std::vector<std::string> phrases{"stop", "cancel"};
  BargeIn r;
  std::vector<std::unique_ptr<Recognizer>> recs;
  for (int w = 0; w < threads; ++w) recs.push_back(std::make_unique<Recognizer>(rc));
  std::mutex mu;
  parallel_for(int(phrases.size() * variants.size()), threads, [&](int i, int w) {
    const size_t p = size_t(i) / variants.size(), v = size_t(i) % variants.size();
    size_t speech_end = 0;
    Audio mic = render(phrases[p], variants[v], snr, 1.5, 0.8, &speech_end);
    const Audio silent = mic;  // the same words and noise while HIDA is quiet
    // HIDA's sentence as played (looped to the clip), and its echo at the wearer's level.
    std::vector<int16_t> played(mic.samples.size());
    for (size_t k = 0; k < played.size(); ++k) played[k] = hida.samples[k % hida.samples.size()];
    std::vector<double> echo(played.size(), 0.0);
    for (size_t k = 0; k < echo.size(); ++k)
      for (auto [delay, gain] : {std::pair{80, 1.0}, std::pair{112, 0.3}})
        if (k >= size_t(delay)) echo[k] += gain * played[k - size_t(delay)];
    const size_t said = size_t(1.5 * kCaptureRate);
    const double speech_db = rms_dbfs({mic.samples.data() + said, speech_end - said});
    std::vector<int16_t> echo16(echo.size());
    for (size_t k = 0; k < echo.size(); ++k)
      echo16[k] = int16_t(std::clamp(echo[k], -32768.0, 32767.0));
    const double echo_db = rms_dbfs(echo16);
    const double g = std::pow(10.0, (speech_db - echo_db) / 20);
    for (size_t k = 0; k < mic.samples.size(); ++k)
      mic.samples[k] = int16_t(std::clamp(double(mic.samples[k]) + g * echo[k], -32768.0, 32767.0));
    // The canceller runs all along; the recogniser listens from 0.5 s before the word, as for
    // the other commands (a command wait that starts at the wake).
    EchoCanceller aec;
    Audio cleaned;
    aec.process(mic.samples, played, cleaned.samples);
    const auto listened = [&](const Audio& a) {
      Audio part;
      part.samples.assign(a.samples.begin() + long(said - kCaptureRate / 2), a.samples.end());
      return part;
    };
    const UserCommand want = parse_command(phrases[p]);
    const bool quiet =
        parse_command(recognise_command(*recs[size_t(w)], listened(silent)).words) == want;
    const bool raw =
        parse_command(recognise_command(*recs[size_t(w)], listened(mic)).words) == want;
    const bool clean =
        parse_command(recognise_command(*recs[size_t(w)], listened(cleaned)).words) == want;
    std::lock_guard lock(mu);
    ++r.trials;
    r.heard_silent += quiet;
    r.heard_raw += raw;
    r.heard_cancelled += clean;
  });
  return r;
}

// What the dialogue makes of one spoken command at a confirmation margin: acted on at once, or
// asked back; asked back, the wearer answers "yes" when the question names what they said and
// "no" otherwise, in the same voice and noise, heard by the recogniser in answer mode.
struct ConfirmationRates {
  int trials = 0, asked = 0, wrong_acted = 0, right_acted = 0;
  double percent(int n) const { return trials ? 100.0 * n / trials : 0; }
};

ConfirmationRates measure_confirmation(const std::vector<std::string>& phrases,
                                       const std::vector<Variant>& variants,
                                       const CommandRates& cmd, const RecognizerOptions& rc,
                                       const Noise& snr, double confirm_margin, int threads) {
  DialogueOptions options;
  options.confirm_margin = confirm_margin;
  const Dialogue dialogue(options);
  ConfirmationRates out;
  std::vector<std::unique_ptr<Recognizer>> recs;
  for (int w = 0; w < threads; ++w) recs.push_back(std::make_unique<Recognizer>(rc));
  std::mutex mu;
  parallel_for(int(cmd.trials.size()), threads, [&](int i, int w) {
    const Trial& t = cmd.trials[size_t(i)];
    const UserCommand said = parse_command(phrases[t.phrase]);
    Event heard{Event::Kind::command};
    heard.command = t.heard;
    heard.spoken = true;
    heard.margin = t.margin;
    bool acted = t.heard.kind != CommandKind::unknown, asked = false;
    if (acted && dialogue.needs_confirmation(heard)) {
      asked = true;
      const bool right = t.heard == said;
      const Audio a = render(right ? "yes" : "no", variants[t.variant], snr, 0.5, 0.8);
      const Heard h = recognise_command(*recs[size_t(w)], a, Recognizer::Mode::answer);
      Event answer{Event::Kind::command};
      answer.command = parse_command(h.words);
      answer.spoken = true;
      answer.margin = h.margin;
      acted = answer.command.kind == CommandKind::yes && !dialogue.needs_confirmation(answer);
    }
    std::lock_guard lock(mu);
    ++out.trials;
    out.asked += asked;
    if (acted) ++(t.heard == said ? out.right_acted : out.wrong_acted);
  });
  return out;
}

// Commands heard as another command (not as nothing): what would be acted on wrongly without
// confirmation.
int wrong_heard(const std::vector<std::string>& phrases, const CommandRates& cmd) {
  return int(std::count_if(cmd.trials.begin(), cmd.trials.end(), [&](const Trial& t) {
    return t.heard.kind != CommandKind::unknown && t.heard != parse_command(phrases[t.phrase]);
  }));
}

// Commands heard per voice and per noise: which synthesiser or noise the misses come from.
void print_per_voice(const std::vector<std::string>& phrases, const std::vector<Variant>& variants,
                     const CommandRates& cmd) {
  std::map<std::string, std::pair<int, int>> by_voice, by_noise;  // right, all
  for (const Trial& t : cmd.trials) {
    const bool right = t.heard == parse_command(phrases[t.phrase]);
    const Variant& v = variants[t.variant];
    auto& a = by_voice[v.style.voice + " " + std::to_string(v.style.rate_wpm)];
    auto& b = by_noise[noise_name(v.noise)];
    a.first += right, ++a.second, b.first += right, ++b.second;
  }
  std::string line = "commands heard per voice:";
  for (const auto& [k, n] : by_voice)
    line += hida::strprintf(" %s %.0f%%,", k.c_str(), 100.0 * n.first / n.second);
  std::printf("%s\n", line.c_str());
  line = "commands heard per noise (of its variants):";
  for (const auto& [k, n] : by_noise)
    line += hida::strprintf(" %s %.1f%%,", k.c_str(), 100.0 * n.first / n.second);
  std::printf("%s\n", line.c_str());
}

// Per margin threshold, without answers: the commands asked back and the wrong ones acted on at
// once. The shipped voice.confirm_margin is chosen from this table on the tune split.
void print_calibration(const std::vector<std::string>& phrases, const CommandRates& cmd) {
  std::printf(
      "confirmation margin calibration (%zu commands): threshold, asked back %%, wrong acted on at once %%\n",
      cmd.trials.size());
  for (double threshold : {0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 40.0, 50.0}) {
    DialogueOptions options;
    options.confirm_margin = threshold;
    const Dialogue dialogue(options);
    int asked = 0, wrong = 0;
    for (const Trial& t : cmd.trials) {
      Event e{Event::Kind::command};
      e.command = t.heard;
      e.spoken = true;
      e.margin = t.margin;
      if (t.heard.kind == CommandKind::unknown) continue;
      if (dialogue.needs_confirmation(e)) ++asked;
      else wrong += t.heard != parse_command(phrases[t.phrase]);
    }
    std::printf("  %5.1f %6.1f %6.2f\n", threshold, 100.0 * asked / double(cmd.trials.size()),
                100.0 * wrong / double(cmd.trials.size()));
  }
}

// Every hit is kept (no wake check) and its check score recorded, so each check threshold's
// rates come from the same runs: a dropped hit restarts the spotter exactly as a wake does here.
void sweep(const std::vector<std::string>& phrases, const std::vector<double>& thresholds,
           const std::vector<double>& checks, double minutes, const Noise& snr, int n_variants,
           int threads) {
  std::printf(
      "sweep: %zu phrases x %zu thresholds x %zu checks, %d wake variants, %.0f min conversation, real speech\n",
      phrases.size(), thresholds.size(), checks.size(), n_variants, minutes);
  const Audio conv = synthetic_conversation(minutes * 60, snr, 99);
  const Audio real = real_speech(snr);
  struct Job {
    std::string phrase;
    double threshold;
    std::vector<std::optional<double>> hits = {};
    std::vector<double> fa_conv = {}, fa_real = {};
  };
  std::vector<Job> jobs;
  for (const auto& p : phrases)
    for (double t : thresholds) jobs.push_back({p, t});
  std::vector<std::vector<WakeClip>> clips;
  for (const auto& p : phrases) clips.push_back(wake_clips(p, n_variants, snr));
  parallel_for(int(jobs.size()), threads, [&](int i, int) {
    Job& j = jobs[size_t(i)];
    RecognizerOptions rc;
    rc.wake_phrase = j.phrase;
    rc.wake_threshold = j.threshold;
    rc.wake_check = -std::numeric_limits<double>::infinity();
    const size_t pi = size_t(std::find(phrases.begin(), phrases.end(), j.phrase) - phrases.begin());
    j.hits = detect_wakes(clips[pi], rc);
    j.fa_conv = wake_checks(conv, rc);
    j.fa_real = wake_checks(real, rc);
  });
  std::printf("%-14s %9s %7s %8s %12s %12s\n", "phrase", "threshold", "check", "detect%",
              "fa/h synth", "fa/h real");
  for (const Job& j : jobs)
    for (double c : checks)
      std::printf("%-14s %9.0e %7.2f %8.1f %12.2f %12.2f\n", j.phrase.c_str(), j.threshold, c,
                  100.0 * passing(j.hits, c) / n_variants,
                  passing(j.fa_conv, c) * 3600 / conv.duration_s(),
                  passing(j.fa_real, c) * 3600 / real.duration_s());
}

// The same commands without the noise suppressor (the baseline) and nearly clean (the acoustic
// model's ceiling on these voices); returns the baseline's error rate in percent.
double measure_baselines(const std::vector<std::string>& phrases,
                         const std::vector<Variant>& variants, const RecognizerOptions& rc,
                         const Noise& snr, int threads) {
  RecognizerOptions raw = rc;
  raw.suppress_noise = false;
  const CommandRates base = measure_commands(phrases, variants, raw, snr, threads, false);
  std::printf(
      "commands without the noise suppressor (baseline): %.1f %% overall; worst '%s' %d/%zu\n",
      base.overall_percent(), phrases[base.worst()].c_str(), base.correct[base.worst()],
      variants.size());
  // Below 95 % nearly clean is a mismatch between pocketsphinx's model and the synthesised voices
  // that no noise handling can recover (and a little noise, not digital silence, so the
  // endpointing is the noisy runs').
  const Noise quiet{kNearCleanSnrDb, snr.kind};
  const CommandRates clean = measure_commands(phrases, variants, rc, quiet, threads, false);
  size_t below = 0;
  for (size_t p = 0; p < phrases.size(); ++p) below += clean.under_goal(p);
  std::printf(
      "commands at %.0f dB SNR (near clean, the acoustic model's ceiling on these voices): %.1f %% overall; "
      "worst '%s' %d/%zu; %zu phrases under 95 %%\n",
      kNearCleanSnrDb, clean.overall_percent(), phrases[clean.worst()].c_str(),
      clean.correct[clean.worst()], variants.size(), below);
  return 100 - base.overall_percent();
}

// The real recording through the same path, with the grammar it belongs to.
bool goforward_recognised(const RecognizerOptions& rc) {
  std::ifstream g(kSpeechDir + "/goforward.gram");
  RecognizerOptions grc = rc;
  grc.grammar.assign(std::istreambuf_iterator<char>(g), {});
  Recognizer rec(grc);
  const std::string heard = recognise_command(rec, read_audio(kSpeechDir + "/goforward.raw")).words;
  std::printf("goforward.raw: heard '%s'\n", heard.c_str());
  return heard == "go forward ten meters";
}

void print_wakes_per_voice(const std::vector<std::optional<double>>& detected,
                           const std::vector<Variant>& variants, const Noise& snr) {
  std::map<std::string, std::pair<int, int>> by_voice;  // detected, all
  for (size_t i = 0; i < detected.size(); ++i) {
    auto& n = by_voice[variants[i].style.voice + " " + std::to_string(variants[i].style.rate_wpm) +
                       " " + noise_name(snr.kind.value_or(variants[i].noise))];
    n.first += detected[i].has_value(), ++n.second;
  }
  std::string line = "wake per voice, speed and noise:";
  for (const auto& [k, n] : by_voice)
    line += hida::strprintf(" %s %d/%d,", k.c_str(), n.first, n.second);
  std::printf("%s\n", line.c_str());
}

struct FalseAccepts {
  int real = 0, synthetic = 0;
  double real_s = 0, synthetic_s = 0;
  double kws_real_time = 0;  // keyword spotting's CPU per second of audio
};

// False wakes in real speech and in `minutes` of synthetic conversation with noise.
FalseAccepts count_false_accepts(const RecognizerOptions& rc, const Noise& snr, double minutes,
                                 int threads) {
  FalseAccepts fa;
  const Audio real = real_speech(snr);
  fa.real = int(wake_checks(real, rc).size());
  fa.real_s = real.duration_s();
  const Audio conv = synthetic_conversation(minutes * 60, snr, 42);
  std::vector<int> parts(size_t(threads), 0);
  std::vector<double> kws_cpu(size_t(threads), 0);
  // Split the conversation across workers; each part is an independent stream.
  const size_t part = conv.samples.size() / size_t(threads) + 1;
  parallel_for(threads, threads, [&](int i, int) {
    const size_t b = size_t(i) * part, e = std::min(conv.samples.size(), b + part);
    Audio piece{kCaptureRate, std::vector<int16_t>(conv.samples.begin() + long(b),
                                                   conv.samples.begin() + long(e))};
    parts[size_t(i)] = int(wake_checks(piece, rc, &kws_cpu[size_t(i)]).size());
  });
  fa.synthetic = std::accumulate(parts.begin(), parts.end(), 0);
  fa.synthetic_s = conv.duration_s();
  fa.kws_real_time = std::accumulate(kws_cpu.begin(), kws_cpu.end(), 0.0) / conv.duration_s();
  std::printf("false accepts: real speech %d in %.1f s; synthetic conversation %d in %.1f min\n",
              fa.real, fa.real_s, fa.synthetic, fa.synthetic_s / 60);
  return fa;
}

// Wake phrase end -> first earcon sample at the sink, streaming 20 ms chunks as the microphone
// delivers them (a chunk exists only once its last sample is captured). Only the clips with the
// phrase alone: in the others the speech ends with the command. Seconds, sorted.
std::vector<double> wake_to_earcon_latencies(const std::vector<WakeClip>& clips,
                                             const RecognizerOptions& rc) {
  std::vector<double> latencies;
  {
    auto sink_owner = std::make_unique<TimingSink>();
    TimingSink* sink = sink_owner.get();
    Speaker speaker(std::move(sink_owner), {});
    Recognizer rec(rc);
    Dialogue dialogue;
    const size_t chunk = kCaptureRate / 50;
    for (const WakeClip& c : clips) {
      if (!c.alone) continue;
      rec.set_mode(Recognizer::Mode::wake);
      for (size_t i = 0; i < c.audio.samples.size(); i += chunk) {
        const size_t n = std::min(chunk, c.audio.samples.size() - i);
        const auto t0 = Clock::now();
        bool woke = false;
        for (const auto& r : rec.feed({c.audio.samples.data() + i, n}))
          if (r.kind == Recognition::Kind::wake)
            for (const Action& a : dialogue.handle({Event::Kind::wake, double(i) / kCaptureRate}))
              if (a.kind == Action::Kind::earcon) speaker.play(a.earcon), woke = true;
        if (!woke) continue;
        std::optional<Clock::time_point> first;
        for (int k = 0; k < 200 && !(first = sink->take()); ++k)
          std::this_thread::sleep_for(std::chrono::milliseconds(1));
        const double audio_wait = double(long(i + n) - long(c.speech_end)) / kCaptureRate;
        if (first)
          latencies.push_back(audio_wait + std::chrono::duration<double>(*first - t0).count());
        speaker.wait_idle(std::chrono::seconds(1));
        dialogue.handle({Event::Kind::tick, 1e9});  // back to idle
        break;
      }
    }
  }
  std::sort(latencies.begin(), latencies.end());
  return latencies;
}

int run(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // progress lines appear as they are measured
  CLI::App app{"Voice: command and wake recognition, false accepts, latency, speed"};
  std::string config_path;
  double snr_db = 10, minutes = 60;
  std::string color = "mixed";
  int n_variants = 27, threads = 2;  // 27: each test voice in each noise
  bool do_sweep = false;
  std::vector<std::string> sweep_phrases{"hida", "okay hida", "hello hida", "hey hida"};
  std::vector<double> sweep_thresholds{1e-10, 1e-15, 1e-20, 1e-25, 1e-30};
  std::vector<double> sweep_checks{-std::numeric_limits<double>::infinity()};
  app.add_option("--config", config_path, "hida.yaml to take voice.* from");
  app.add_option("--snr", snr_db, "noise level, dB below speech")->capture_default_str();
  app.add_option("--noise", color,
                 "white | pink | fan | babble | mixed (white, babble and fan in turn)")
      ->check(CLI::IsMember({"white", "pink", "fan", "babble", "mixed"}))
      ->capture_default_str();
  app.add_option("--variants", n_variants, "voice x speed x noise variants per phrase")
      ->capture_default_str();
  app.add_option("--minutes", minutes, "synthetic conversation for false accepts")
      ->capture_default_str();
  app.add_option("--threads", threads, "recognisers run in parallel")->capture_default_str();
  std::string split = "test";
  app.add_option("--split", split,
                 "test: the voices the goals are measured on; tune: other voices, speeds "
                 "and noise seeds, for choosing parameters")
      ->check(CLI::IsMember({"test", "tune"}))
      ->capture_default_str();
  std::vector<std::string> only_commands;
  app.add_option("--commands", only_commands,
                 "measure only the command phrases containing one of these "
                 "(a quick subset while iterating; the goals need all)");
  app.add_option("--misses", g_max_misses, "command misses printed")->capture_default_str();
  bool no_baseline = false, commands_only = false, barge_in_only = false;
  app.add_flag("--no-baseline", no_baseline,
               "skip the commands without the noise suppressor and the near-clean ones");
  app.add_flag("--commands-only", commands_only,
               "stop after the commands (no wake, false accepts, latency)");
  app.add_flag("--barge-in", barge_in_only,
               "measure only 'stop' and 'cancel' said while HIDA speaks, with and without the "
               "echo canceller");
  app.add_flag("--sweep", do_sweep, "measure wake phrase x threshold candidates instead");
  app.add_option("--phrases", sweep_phrases, "sweep: wake phrases");
  app.add_option("--thresholds", sweep_thresholds, "sweep: thresholds");
  app.add_option("--checks", sweep_checks,
                 "sweep: wake check thresholds (log-likelihood ratio per frame)");
  HIDA_CLI_PARSE(app, argc, argv);
  const std::map<std::string, NoiseKind> kinds{{"white", NoiseKind::white},
                                               {"pink", NoiseKind::pink},
                                               {"fan", NoiseKind::fan},
                                               {"babble", NoiseKind::babble}};
  const Noise snr{snr_db, color == "mixed" ? std::nullopt : std::optional(kinds.at(color))};
  use_split(split == "tune" ? Split::tune : Split::test);
  if (do_sweep) {
    sweep(sweep_phrases, sweep_thresholds, sweep_checks, minutes, snr, n_variants, threads);
    return 0;
  }

  const Settings voice_settings =
      config_path.empty() ? Settings{} : hida::load_config(config_path).voice;
  const RecognizerOptions rc = RecognizerOptions::from(voice_settings);
  const double confirm_margin = DialogueOptions::from(voice_settings).confirm_margin;
  std::printf(
      "voice bench: wake '%s' at %g, check %g (nan = none), %d %s variants (voices x speeds), %s noise at %.0f dB SNR\n",
      rc.wake_phrase.c_str(), rc.wake_threshold, rc.wake_check.value_or(NAN), n_variants,
      split.c_str(), color.c_str(), snr_db);
  const auto variants = make_variants(n_variants);

  // 0. Barge-in: the commands that interrupt HIDA, said while it speaks.
  const BargeIn barge = measure_barge_in(variants, rc, snr, threads);
  std::printf(
      "barge-in: 'stop' and 'cancel' x %zu variants while HIDA speaks (its echo at the speech's "
      "level): heard %.1f %% without echo cancellation, %.1f %% with; %.1f %% while HIDA is "
      "silent\n",
      variants.size(), barge.percent(barge.heard_raw), barge.percent(barge.heard_cancelled),
      barge.percent(barge.heard_silent));
  auto print_barge_in_goal = [&] {
    hida::cli::print_goal("barge_in_heard", barge.percent(barge.heard_cancelled), "%", ">=", 90);
  };
  if (barge_in_only) {
    print_barge_in_goal();
    return 0;
  }

  // 1. Every grammar command, every variant, through the command search; the same without the
  // noise suppressor as the baseline.
  std::vector<std::string> phrases = command_phrases();
  if (!only_commands.empty()) {
    std::erase_if(phrases, [&](const std::string& p) {
      return std::none_of(only_commands.begin(), only_commands.end(),
                          [&](const std::string& c) { return p.find(c) != std::string::npos; });
    });
    if (phrases.empty()) throw hida::Error("--commands: no command phrase contains any of them");
  }
  const double base_error =
      no_baseline ? NAN : measure_baselines(phrases, variants, rc, snr, threads);
  const CommandRates cmd = measure_commands(phrases, variants, rc, snr, threads, true);
  const size_t worst = cmd.worst();
  const std::string vs_base =
      std::isnan(base_error)
          ? std::string()
          : hida::strprintf(" (%.2fx the baseline's errors)",
                            (100 - cmd.overall_percent()) / std::max(1e-9, base_error));
  std::printf("commands: %zu phrases x %zu variants: %.1f %% overall%s; worst '%s' %d/%zu\n",
              phrases.size(), variants.size(), cmd.overall_percent(), vs_base.c_str(),
              phrases[worst].c_str(), cmd.correct[worst], variants.size());
  std::string below;
  for (size_t p = 0; p < phrases.size(); ++p)
    if (cmd.under_goal(p))
      below += hida::strprintf(" '%s' %d,", phrases[p].c_str(), cmd.correct[p]);
  if (!below.empty())
    std::printf("commands under 95 %% (of %zu):%s\n", variants.size(), below.c_str());
  print_per_voice(phrases, variants, cmd);
  const double cmd_rt = cmd.cpu_s / cmd.audio_s;
  const double worst_rate = 100.0 * cmd.correct[worst] / double(variants.size());

  // 1b. Confirmation: what the dialogue acts on at voice.confirm_margin, answers included.
  print_calibration(phrases, cmd);
  const ConfirmationRates conf =
      measure_confirmation(phrases, variants, cmd, rc, snr, confirm_margin, threads);
  std::printf(
      "confirmation at margin %.1f: %.1f %% asked back; acted on: %.1f %% right, %.2f %% wrong "
      "(without confirmation: %.1f %% right, %.2f %% wrong)\n",
      confirm_margin, conf.percent(conf.asked), conf.percent(conf.right_acted),
      conf.percent(conf.wrong_acted), cmd.overall_percent(),
      100.0 * wrong_heard(phrases, cmd) / double(cmd.trials.size()));
  auto print_command_goals = [&] {
    hida::cli::print_goal("command_recognition", cmd.overall_percent(), "%", ">=", 90);
    hida::cli::print_goal("command_recognition_worst", worst_rate, "%", ">=", 95);
    hida::cli::print_goal("wrong_commands_acted_on", conf.percent(conf.wrong_acted), "%", "<=", 1);
    hida::cli::print_goal("commands_confirmed", conf.percent(conf.asked), "%", "<=", 10);
  };
  if (commands_only) {
    std::printf("recogniser cost: commands %.3f x real time (one core)\n", cmd_rt);
    print_barge_in_goal();
    print_command_goals();
    return 0;
  }

  const bool goforward_ok = goforward_recognised(rc);

  // 3. Wake detection on synthetic variants.
  const auto clips = wake_clips(rc.wake_phrase, n_variants, snr);
  const auto detected = detect_wakes(clips, rc);
  const int hits =
      int(std::count_if(detected.begin(), detected.end(), [](auto c) { return c.has_value(); }));
  std::printf("wake: %d/%d synthetic variants detected\n", hits, n_variants);
  print_wakes_per_voice(detected, variants, snr);

  const FalseAccepts fa = count_false_accepts(rc, snr, minutes, threads);

  const std::vector<double> latencies = wake_to_earcon_latencies(clips, rc);
  const double lat_med = latencies.empty() ? NAN : latencies[latencies.size() / 2];
  const double lat_max = latencies.empty() ? NAN : latencies.back();
  std::printf("latency wake end -> earcon: median %.0f ms, max %.0f ms over %zu wakes\n",
              lat_med * 1e3, lat_max * 1e3, latencies.size());
  std::printf(
      "recogniser cost: commands %.3f x real time, keyword spotting %.3f x real time (one core each)\n",
      cmd_rt, fa.kws_real_time);

  print_barge_in_goal();
  print_command_goals();
  hida::cli::print_goal("goforward_real", goforward_ok ? 1 : 0, "recognised", ">=", 1);
  hida::cli::print_goal("wake_detection", 100.0 * hits / n_variants, "%", ">=", 95);
  hida::cli::print_goal("false_accepts_real", fa.real * 3600 / fa.real_s, "per hour", "<=", 1);
  hida::cli::print_goal("false_accepts_synthetic", fa.synthetic * 3600 / fa.synthetic_s, "per hour",
                        "<=", 1);
  hida::cli::print_goal("wake_to_earcon_latency_max", lat_max * 1e3, "ms", "<=", 300);
  hida::cli::print_goal("recogniser_real_time_factor", std::max(cmd_rt, fa.kws_real_time), "x",
                        "<=", 0.2);
  return 0;
}

}  // namespace

extern const hida::cli::Command hida_bench_voice;
const hida::cli::Command hida_bench_voice = {
    "voice", "voice: recognition, false accepts, latency, speed", &run};
