// pocketsphinx 5prealpha behind hida::voice::Recognizer. This is the only translation unit that
// sees sphinxbase: its prim_type.h typedefs int64 differently from OpenCV (platform-notes.md).
#include <pocketsphinx.h>
#include <sphinxbase/err.h>

#include <cmath>
#include <map>
#include <optional>
#include <sstream>

#include "hida/core/error.hpp"
#include "hida/core/log.hpp"
#include "hida/voice/voice.hpp"

namespace hida::voice {
namespace {

constexpr int kFramesPerSecond = 100;  // pocketsphinx's default -frate
// A command is short: force a decision when someone keeps talking.
constexpr double kMaxCommandSeconds = 6.0;

// Words HIDA needs that the CMU dictionary lacks (ARPAbet, as ps_add_word wants them).
const std::map<std::string, std::string>& extra_words() {
  static const std::map<std::string, std::string> words{
      {"hida", "HH IY D AH"},
  };
  return words;
}

std::vector<std::string> split_words(const std::string& s) {
  std::istringstream in(s);
  std::vector<std::string> out;
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

// One pocketsphinx decoder with the acoustic model and dictionary, freed with its configuration.
struct Decoder {
  cmd_ln_t* cfg = nullptr;
  ps_decoder_t* ps = nullptr;

  explicit Decoder(const std::string& model_dir) {
    const std::string hmm = model_dir + "/en-us";
    const std::string dict = model_dir + "/cmudict-en-us.dict";
    cfg = cmd_ln_init(nullptr, ps_args(), TRUE, "-hmm", hmm.c_str(), "-dict", dict.c_str(), "-logfn",
                      "/dev/null", nullptr);
    if (!cfg) fail("pocketsphinx: bad configuration (model %s)", model_dir.c_str());
    ps = ps_init(cfg);
    if (!ps) {
      cmd_ln_free_r(cfg);
      fail("pocketsphinx: cannot load the acoustic model in %s", hmm.c_str());
    }
  }
  ~Decoder() {
    ps_free(ps);
    cmd_ln_free_r(cfg);
  }
  Decoder(const Decoder&) = delete;
  Decoder& operator=(const Decoder&) = delete;

  void set_grammar(const std::string& grammar) {
    if (ps_set_jsgf_string(ps, "command", grammar.c_str()) < 0)
      fail("voice: the command grammar does not compile (a word outside the dictionary?)");
    if (ps_set_search(ps, "command") < 0) fail("pocketsphinx: cannot switch search");
  }
};

}  // namespace

struct Recognizer::Impl {
  explicit Impl(const std::string& model_dir) : decoder(model_dir), ps(decoder.ps), cfg(decoder.cfg) {}
  Decoder decoder;
  ps_decoder_t* ps;
  cmd_ln_t* cfg;
  // Second pass: the suppressor runs over the whole stream (its noise estimate needs the pauses),
  // and a command, once the first pass has found and endpointed it, is decoded again from the
  // suppressed audio as one utterance, by a decoder of its own (pocketsphinx's -remove_noise
  // tracks the level it is fed: one tuned to the raw stream over-subtracts from the suppressed
  // audio). The first pass keeps the raw audio because pocketsphinx's voice-activity detector
  // misreads the suppressor's residual noise as speech.
  std::optional<NoiseSuppressor> suppressor;
  std::optional<Decoder> clean;
  std::vector<int16_t> cleaned;           // suppressed stream, from stream sample cleaned_start
  int64_t cleaned_start = 0;
  std::vector<int16_t> cleaned_chunk;
  double command_timeout_s = 5;
  Mode mode = Mode::wake;
  int64_t samples_fed = 0;        // stream position
  int64_t utt_start_sample = 0;   // stream position of the current utterance's first sample
  int64_t command_start_sample = 0;  // when command mode began
  bool heard_speech = false;      // command mode: the VAD has opened since the utterance began
  bool in_speech = false;

  double now() const { return double(samples_fed) / kCaptureRate; }
  double utt_time() const { return double(samples_fed - utt_start_sample) / kCaptureRate; }
  double command_time() const { return double(samples_fed - command_start_sample) / kCaptureRate; }

  // Starts an utterance in mode m; `fresh` = a new wait for a command begins now.
  void start(Mode m, bool fresh = true) {
    if (m == Mode::command && fresh) command_start_sample = samples_fed;
    mode = m;
    if (ps_set_search(ps, m == Mode::wake ? "wake" : "command") < 0) fail("pocketsphinx: cannot switch search");
    ps_start_utt(ps);
    utt_start_sample = samples_fed;
    heard_speech = false;
    in_speech = false;
  }

  double to_ln(int32 score) { return logmath_log_to_ln(ps_get_logmath(ps), score); }

  // Closes the command utterance and reports it (empty hypothesis = no command).
  void finish_command(std::vector<Recognition>& out) {
    ps_end_utt(ps);
    int32 score = 0;
    const char* hyp = ps_get_hyp(ps, &score);
    if (hyp && *hyp) {
      std::string words = hyp;
      if (suppressor) second_pass(words, score);
      out.push_back({Recognition::Kind::command, now(), words, to_ln(score)});
    } else if (command_time() < command_timeout_s) {
      // A cough or the tail of the wake word: keep waiting for the command itself.
      start(Mode::command, false);
      return;
    } else {
      out.push_back({Recognition::Kind::no_command, now(), "", 0});
    }
    start(Mode::wake);
  }

  // Keeps the suppressed audio of the last kMaxCommandSeconds and a little more.
  void suppress(std::span<const int16_t> samples) {
    suppressor->process(samples, cleaned_chunk);
    cleaned.insert(cleaned.end(), cleaned_chunk.begin(), cleaned_chunk.end());
    const size_t keep = size_t((kMaxCommandSeconds + 1) * kCaptureRate);
    if (cleaned.size() > 2 * keep) {
      const size_t drop = cleaned.size() - keep;
      cleaned.erase(cleaned.begin(), cleaned.begin() + long(drop));
      cleaned_start += int64_t(drop);
    }
  }

  // Decodes the just-ended command utterance again from the suppressed audio; keeps the first
  // pass's words when the second pass finds nothing.
  void second_pass(std::string& words, int32& score) {
    const int64_t from = std::max(utt_start_sample, cleaned_start) - cleaned_start;
    if (from >= int64_t(cleaned.size())) return;
    ps_decoder_t* d = clean->ps;
    ps_start_utt(d);
    ps_process_raw(d, cleaned.data() + from, size_t(int64_t(cleaned.size()) - from), FALSE, TRUE);
    ps_end_utt(d);
    int32 s = 0;
    const char* hyp = ps_get_hyp(d, &s);
    if (hyp && *hyp) words = hyp, score = s;
  }

  void after_chunk(std::vector<Recognition>& out) {
    const bool speech = ps_get_in_speech(ps);
    const bool speech_ended = in_speech && !speech;
    in_speech = speech;
    if (mode == Mode::wake) {
      int32 score = 0;
      const char* hyp = ps_get_hyp(ps, &score);
      if (hyp && *hyp) {
        const double t = now();
        const double s = to_ln(score);
        ps_end_utt(ps);
        out.push_back({Recognition::Kind::wake, t, "", s});
        start(Mode::command);
      } else if (speech_ended) {
        // Restart at each pause so state (and memory) stays bounded over hours of listening.
        ps_end_utt(ps);
        start(Mode::wake);
      }
      return;
    }
    if (speech) heard_speech = true;
    if ((heard_speech && speech_ended) || utt_time() > kMaxCommandSeconds) {
      finish_command(out);
    } else if (!heard_speech && command_time() > command_timeout_s) {
      ps_end_utt(ps);
      out.push_back({Recognition::Kind::no_command, now(), "", 0});
      start(Mode::wake);
    }
  }
};

Recognizer::Recognizer(const RecognizerConfig& config) : impl_(std::make_unique<Impl>(config.model_dir)) {
  Impl& m = *impl_;
  m.command_timeout_s = config.command_timeout_s;
  const std::vector<std::string> wake_words = split_words(config.wake_phrase);
  if (wake_words.empty()) fail("voice.wake_phrase: empty");
  for (const std::string& w : wake_words) {
    if (char* p = ps_lookup_word(m.ps, w.c_str())) {
      ckd_free(p);
      continue;
    }
    auto it = extra_words().find(w);
    if (it == extra_words().end())
      fail("voice.wake_phrase: '%s' is not in the pronunciation dictionary", w.c_str());
    ps_add_word(m.ps, w.c_str(), it->second.c_str(), TRUE);
  }
  cmd_ln_set_float_r(m.cfg, "-kws_threshold", config.wake_threshold);
  if (ps_set_keyphrase(m.ps, "wake", config.wake_phrase.c_str()) < 0)
    fail("voice.wake_phrase: pocketsphinx rejected '%s'", config.wake_phrase.c_str());
  const std::string grammar = config.grammar.empty() ? command_grammar() : config.grammar;
  m.decoder.set_grammar(grammar);
  if (config.suppress_noise) {
    m.suppressor.emplace();
    m.clean.emplace(config.model_dir);
    m.clean->set_grammar(grammar);
  }
  m.start(Mode::wake);
}

Recognizer::~Recognizer() { ps_end_utt(impl_->ps); }

std::vector<Recognition> Recognizer::feed(std::span<const int16_t> samples) {
  std::vector<Recognition> out;
  Impl& m = *impl_;
  if (m.suppressor) m.suppress(samples);
  // 10 ms steps: a wake is acted on within one frame of being detected, and the VAD state is
  // seen at frame resolution.
  constexpr size_t kStep = kCaptureRate / kFramesPerSecond;
  for (size_t i = 0; i < samples.size(); i += kStep) {
    const size_t n = std::min(kStep, samples.size() - i);
    ps_process_raw(m.ps, samples.data() + i, n, FALSE, FALSE);
    m.samples_fed += int64_t(n);
    m.after_chunk(out);
  }
  return out;
}

std::vector<Recognition> Recognizer::finish() {
  std::vector<Recognition> out;
  Impl& m = *impl_;
  if (m.mode == Mode::command && m.heard_speech) {
    m.finish_command(out);
  } else {
    ps_end_utt(m.ps);
    m.start(m.mode);
  }
  return out;
}

void Recognizer::set_mode(Mode mode) {
  if (mode == impl_->mode) return;
  ps_end_utt(impl_->ps);
  impl_->start(mode);
}

Recognizer::Mode Recognizer::mode() const { return impl_->mode; }
double Recognizer::stream_time_s() const { return impl_->now(); }

}  // namespace hida::voice
