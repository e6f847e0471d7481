// pocketsphinx 5prealpha behind hida::voice::Recognizer. This is the only translation unit that
// sees sphinxbase: its prim_type.h typedefs int64 differently from OpenCV.
#include <pocketsphinx.h>
#include <sphinxbase/err.h>
#include <sphinxbase/fsg_model.h>
#include <sphinxbase/jsgf.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <sstream>
#include <utility>

#include "hida/core/error.hpp"
#include "hida/core/log.hpp"
#include "hida/voice/voice.hpp"

namespace hida::voice {
namespace {

constexpr int kFramesPerSecond = 100;  // pocketsphinx's default -frate
constexpr int kSamplesPerFrame = kCaptureRate / kFramesPerSecond;
constexpr int kCheckMarginFrames = 20;
constexpr int kSenoneScoreShift =
    10;  // pocketsphinx's SENSCR_SHIFT: acoustic scores are stored >> 10
// A command is short: force a decision when someone keeps talking.
constexpr double kMaxCommandSeconds = 6.0;

// Words HIDA needs that the CMU dictionary lacks (ARPAbet, as ps_add_word wants them).
const std::map<std::string, std::string>& extra_words() {
  static const std::map<std::string, std::string> words{
      {"hida", "HH IY D AH"},
  };
  return words;
}

// Second pronunciations of command words, added to every decoder: the CMU dictionary is
// American, and voices of England (espeak-ng's "en" and en-gb among them) say these words in ways
// its acoustic model misses:
// - "help" and "tell" with a vocalised /l/ and an unreleased /p/ ("help" was heard as "detailed");
// - "shelf" and "bath" with the final voiceless fricative lost in noise (and /th/ backed);
// - non-rhotic forms: final "-er" as /ah/, "four" and "start" without /r/, "door" with /ow/.
// Each was kept only where it raised the commands heard on both splits of `hida bench voice`
// (the figures are in the commit history of this table); forms that did not ("stop", "exit" and
// "desk" without their final consonants, "more", "wardrobe", "detailed", "wall") are left out.
constexpr std::pair<const char*, const char*> kAlternatePronunciations[] = {
    {"help(2)", "HH EH OW"},        {"tell(2)", "T EH OW"},
    {"start(2)", "S T AA T"},       {"shelf(2)", "SH EH L"},
    {"bath(2)", "B AA TH"},         {"door(2)", "D OW R"},
    {"doorway(2)", "D OW R W EY"},  {"four(2)", "F AO"},
    {"poster(2)", "P OW S T AH"},   {"dresser(2)", "D R EH S AH"},
    {"cupboard(2)", "K AH B AH D"}, {"furniture(2)", "F ER N IH CH AH"},
    {"picture(2)", "P IH K CH AH"}, {"shower(2)", "SH AW AH"},
};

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
  std::string phone_loop;  // the phone-loop search's name, if it has one

  // checker: the voice-activity detector is off (every frame is decoded) and the phone loop
  // uses context-independent phones (a tenth of the cost of triphones).
  // dither: digital silence (a muted or dropped headset, the pause around a file's speech, the
  // suppressor's output in a pause) gives the front end log(0) energies that throw its noise and
  // mean tracking off: clean "help" was heard as "detailed". Half a bit of dither, from a fixed
  // seed so decoding stays reproducible. Only on the second pass: on the wake spotter it caused
  // false wakes in the real speech of `hida bench voice`.
  // pocketsphinx's default -topn 4 (Gaussians scored exactly per senone) stays, on both passes:
  // a larger one heard slightly more commands in noise, but from 8 up it turns a clean "help" in
  // digital silence into "detailed" (Recognizer.CommandsInDigitalSilence).
  explicit Decoder(const std::string& model_dir, bool checker = false, bool dither = false) {
    const std::string hmm = model_dir + "/en-us";
    const std::string dict = model_dir + "/cmudict-en-us.dict";
    cfg = cmd_ln_init(nullptr, ps_args(), TRUE, "-hmm", hmm.c_str(), "-dict", dict.c_str(),
                      "-logfn", "/dev/null", "-remove_silence", checker ? "no" : "yes",
                      "-allphone_ci", checker ? "yes" : "no", "-dither", dither ? "yes" : "no",
                      "-seed", "1", nullptr);
    if (!cfg) fail("pocketsphinx: bad configuration (model %s)", model_dir.c_str());
    ps = ps_init(cfg);
    if (!ps) {
      cmd_ln_free_r(cfg);
      fail("pocketsphinx: cannot load the acoustic model in %s", hmm.c_str());
    }
    for (const auto& [word, phones] : kAlternatePronunciations)
      ps_add_word(ps, word, phones, FALSE);
  }
  ~Decoder() {
    // pocketsphinx 5prealpha frees a phone loop without its last backtrace (LeakSanitizer: one
    // segment list per decoder); an empty utterance makes the search clear it first.
    if (!phone_loop.empty() && ps_set_search(ps, phone_loop.c_str()) >= 0) {
      ps_start_utt(ps);
      ps_end_utt(ps);
    }
    ps_free(ps);
    cmd_ln_free_r(cfg);
  }
  Decoder(const Decoder&) = delete;
  Decoder& operator=(const Decoder&) = delete;

  bool set_phone_loop(const char* name, const std::string& phone_lm) {
    if (ps_set_allphone_file(ps, name, phone_lm.c_str()) < 0) return false;
    phone_loop = name;
    return true;
  }

  // The command search, and the answer search (the same grammar and "yes" / "no").
  void set_grammars(const std::string& command, const std::string& answer) {
    if (!set_jsgf("command", command) || !set_jsgf("answer", answer))
      fail("voice: the command grammar does not compile (a word outside the dictionary?)");
  }

  // ps_set_jsgf_string without its leak: pocketsphinx 5prealpha never frees the parsed grammar
  // (LeakSanitizer over the soak: one jsgf_t and ~1000 rule nodes per search). Same steps, the
  // first public rule at the decoder's language weight, then both intermediate models freed
  // (the search keeps its own reference to the FSG).
  bool set_jsgf(const char* name, const std::string& grammar) {
    jsgf_t* jsgf = jsgf_parse_string(grammar.c_str(), nullptr);
    if (!jsgf) return false;
    bool ok = false;
    if (jsgf_rule_t* rule = jsgf_get_public_rule(jsgf)) {
      const float lw = float(cmd_ln_float_r(ps_get_config(ps), "-lw"));
      if (fsg_model_t* fsg = jsgf_build_fsg(jsgf, rule, ps_get_logmath(ps), lw)) {
        ok = ps_set_fsg(ps, name, fsg) >= 0;
        fsg_model_free(fsg);
      }
    }
    jsgf_grammar_free(jsgf);
    return ok;
  }

  // Adds the words of `phrase` that the CMU dictionary lacks from extra_words().
  void add_words(const std::string& phrase) {
    for (const std::string& w : split_words(phrase)) {
      if (char* p = ps_lookup_word(ps, w.c_str())) {
        ckd_free(p);
        continue;
      }
      auto it = extra_words().find(w);
      if (it == extra_words().end())
        fail("voice.wake_phrase: '%s' is not in the pronunciation dictionary", w.c_str());
      ps_add_word(ps, w.c_str(), it->second.c_str(), TRUE);
    }
  }

  // Decodes `audio` as one utterance with `search`: the best path's words and path score
  // (pocketsphinx's log units), or nothing when the search found no path.
  std::optional<std::pair<std::string, int32>> decode(const char* search,
                                                      std::span<const int16_t> audio) {
    if (ps_set_search(ps, search) < 0) fail("pocketsphinx: cannot switch search");
    ps_start_utt(ps);
    ps_process_raw(ps, audio.data(), audio.size(), FALSE, TRUE);
    ps_end_utt(ps);
    int32 score = 0;
    const char* hyp = ps_get_hyp(ps, &score);
    if (!hyp || !*hyp) return std::nullopt;
    return std::pair{std::string(hyp), score};
  }

  // Decodes `audio` as one utterance with `search`; the acoustic score of the best path (natural
  // log, relative to the best senone of each frame: pocketsphinx normalises them so) and its
  // frame count, or nothing when the search found no path.
  std::optional<std::pair<double, int>> acoustic_score(const char* search,
                                                       std::span<const int16_t> audio) {
    if (!decode(search, audio)) return std::nullopt;
    double ascr = 0;
    for (ps_seg_t* seg = ps_seg_iter(ps); seg; seg = ps_seg_next(seg)) {
      int32 a = 0, l = 0, b = 0;
      ps_seg_prob(seg, &a, &l, &b);
      ascr += logmath_log_to_ln(ps_get_logmath(ps), a);
    }
    ascr *= double(1 << kSenoneScoreShift);
    return std::pair{ascr, ps_get_n_frames(ps)};
  }
};

// The last samples of a stream, addressed by stream position.
struct History {
  explicit History(double seconds) : keep(size_t(seconds * kCaptureRate)) {}
  size_t keep;
  std::vector<int16_t> samples;
  int64_t start = 0;  // stream position of samples[0]
  void append(std::span<const int16_t> in) {
    samples.insert(samples.end(), in.begin(), in.end());
    if (samples.size() > 2 * keep) {  // amortised: erase in big steps
      const size_t drop = samples.size() - keep;
      samples.erase(samples.begin(), samples.begin() + long(drop));
      start += int64_t(drop);
    }
  }
  // Samples from stream position `from` (clamped to what is kept) to the end.
  std::span<const int16_t> since(int64_t from) const {
    const size_t b = size_t(std::clamp<int64_t>(from - start, 0, int64_t(samples.size())));
    return {samples.data() + b, samples.size() - b};
  }
};

}  // namespace

struct Recognizer::Impl {
  explicit Impl(const std::string& model_dir)
      : decoder(model_dir), ps(decoder.ps), cfg(decoder.cfg) {}
  Decoder decoder;
  ps_decoder_t* ps;
  cmd_ln_t* cfg;
  // Wake check: keyword spotting alone, sensitive enough to hear the phrase in noise, also fires
  // on look-alike speech. Each hit is decoded again, from the raw audio of the hit, two ways: as
  // the wake phrase (a one-path grammar) and as any phones at all (a phone loop). Their acoustic
  // log-likelihood ratio per frame is near 0 when the audio is the phrase and well below when it
  // merely resembles it; hits under wake_check are dropped. The checker's voice-activity detector
  // is off so that both decodes score the same frames. Only made when the check is on: a
  // decoder holds its own acoustic model (~37 MB).
  std::optional<Decoder> checker;
  std::optional<double> wake_check;
  History raw{kMaxCommandSeconds + 1};
  // Second pass: the suppressor runs over the whole stream (its noise estimate needs the pauses),
  // and a command, once the first pass has found and endpointed it, is decoded again from the
  // suppressed audio as one utterance, by a decoder of its own (pocketsphinx's -remove_noise
  // tracks the level it is fed: one tuned to the raw stream over-subtracts from the suppressed
  // audio). The first pass keeps the raw audio because pocketsphinx's voice-activity detector
  // misreads the suppressor's residual noise as speech. Tried and left out (bench, first 10 test
  // variants, 10 dB): parallel model combination instead of the suppressor (the model's static
  // and delta means combined with each command's noise, raw audio, batch CMN) 84.9 % against
  // 88.5 %; a vote of the raw, suppressed and compensated passes, 60.0 against 65.4 % on the 13
  // phrases with the weakest words (stop, start, desk, exit, tub, bath, sink, couch).
  std::optional<NoiseSuppressor> suppressor;
  std::optional<Decoder> clean;
  History cleaned{kMaxCommandSeconds + 1};  // the suppressed stream
  std::vector<int16_t> cleaned_chunk;
  double command_timeout_s = 5;
  bool own_grammar = true;  // command_grammar(), not RecognizerOptions::grammar: rivals are known
  Mode mode = Mode::wake;
  int64_t samples_fed = 0;           // stream position
  int64_t utt_start_sample = 0;      // stream position of the current utterance's first sample
  int64_t command_start_sample = 0;  // when command mode began
  bool heard_speech = false;         // command mode: the VAD has opened since the utterance began
  bool in_speech = false;

  double now() const { return double(samples_fed) / kCaptureRate; }
  double utt_time() const { return double(samples_fed - utt_start_sample) / kCaptureRate; }
  double command_time() const { return double(samples_fed - command_start_sample) / kCaptureRate; }

  // Starts an utterance in mode m; `fresh` = a new wait for a command begins now.
  void start(Mode m, bool fresh = true) {
    if (m != Mode::wake && fresh) command_start_sample = samples_fed;
    mode = m;
    if (ps_set_search(ps, search_name(m)) < 0) fail("pocketsphinx: cannot switch search");
    ps_start_utt(ps);
    utt_start_sample = samples_fed;
    heard_speech = false;
    in_speech = false;
  }

  double to_ln(int32 score) { return logmath_log_to_ln(ps_get_logmath(ps), score); }

  static const char* search_name(Mode m) {
    switch (m) {
      case Mode::wake: return "wake";
      case Mode::command: return "command";
      case Mode::answer: return "answer";
    }
    return "wake";
  }

  // Closes the command utterance and reports it (empty hypothesis = no command).
  void finish_command(std::vector<Recognition>& out) {
    ps_end_utt(ps);
    int32 score = 0;
    const char* hyp = ps_get_hyp(ps, &score);
    if (hyp && *hyp) {
      std::string words = hyp;
      // Without the second pass there is no decoder to weigh rivals on: the margin is unknown.
      double margin = std::numeric_limits<double>::infinity();
      if (suppressor) second_pass(words, score, margin);
      out.push_back({Recognition::Kind::command, now(), words, to_ln(score), 0, margin});
    } else if (command_time() < command_timeout_s) {
      // A cough or the tail of the wake word: keep waiting for the command itself.
      start(mode, false);
      return;
    } else {
      out.push_back({Recognition::Kind::no_command, now(), "", 0});
    }
    start(Mode::wake);
  }

  // Decodes the just-ended command utterance again from the suppressed audio; keeps the first
  // pass's words when the second pass finds nothing (then the margin is 0: unsure).
  void second_pass(std::string& words, int32& score, double& margin) {
    margin = 0;
    const std::span<const int16_t> audio = cleaned.since(utt_start_sample);
    if (audio.empty()) return;
    const auto best = clean->decode(search_name(mode), audio);
    if (!best) return;
    words = best->first;
    score = best->second;
    margin = rival_margin(audio, best->second, words);
  }

  // How much better the heard command fits `audio` than the best of its rivals (every other
  // command the grammar can say, and in answer mode "yes" and "no"): the difference of their
  // path scores, in natural-log units of acoustic likelihood. Infinite when the grammar is not
  // HIDA's own (no rivals known) or nothing else fits at all.
  double rival_margin(std::span<const int16_t> audio, int32 best_score, const std::string& words) {
    if (!own_grammar) return std::numeric_limits<double>::infinity();
    if (!clean->set_jsgf("rivals", command_grammar(parse_command(words), mode == Mode::answer)))
      fail("voice: the rivals of '%s' do not compile", words.c_str());
    const auto rival = clean->decode("rivals", audio);
    if (!rival) return std::numeric_limits<double>::infinity();
    return (to_ln(best_score) - to_ln(rival->second)) * double(1 << kSenoneScoreShift);
  }

  // The wake check's score for a hit that began at stream position `from` (see wake_check).
  double check_wake(int64_t from) {
    // From a little before the spotted start: the phrase grammar and the phone loop both allow
    // silence, the spotter's start can be a few frames late, and the hit is reported a few
    // frames after the phrase's end (the features' look-ahead).
    const std::span<const int16_t> audio = raw.since(from - kCheckMarginFrames * kSamplesPerFrame);
    const auto phrase = checker->acoustic_score("phrase", audio);
    const auto phones = checker->acoustic_score("phones", audio);
    if (!phrase || !phones || phones->second <= 0) return -std::numeric_limits<double>::infinity();
    return (phrase->first - phones->first) / phones->second;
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
        // The spotter counts only the frames its voice-activity detector kept, so its frame
        // numbers are no stream positions; the phrase's length in frames is what they give.
        int first_frame = 0, last_frame = 0;  // of the latest detection
        for (ps_seg_t* seg = ps_seg_iter(ps); seg; seg = ps_seg_next(seg))
          ps_seg_frames(seg, &first_frame, &last_frame);
        ps_end_utt(ps);
        const double check =
            wake_check
                ? check_wake(samples_fed - int64_t(last_frame - first_frame + 1) * kSamplesPerFrame)
                : 0;
        if (!wake_check || check >= *wake_check) {
          out.push_back({Recognition::Kind::wake, t, "", s, check});
          start(Mode::command);
        } else {
          start(Mode::wake);
        }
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

Recognizer::Recognizer(const RecognizerOptions& config)
    : impl_(std::make_unique<Impl>(config.model_dir)) {
  Impl& m = *impl_;
  m.command_timeout_s = config.command_timeout_s;
  m.wake_check = config.wake_check;
  if (split_words(config.wake_phrase).empty()) fail("voice.wake_phrase: empty");
  m.decoder.add_words(config.wake_phrase);
  cmd_ln_set_float_r(m.cfg, "-kws_threshold", config.wake_threshold);
  if (ps_set_keyphrase(m.ps, "wake", config.wake_phrase.c_str()) < 0)
    fail("voice.wake_phrase: pocketsphinx rejected '%s'", config.wake_phrase.c_str());
  if (m.wake_check) {
    m.checker.emplace(config.model_dir, true);
    m.checker->add_words(config.wake_phrase);
    const std::string phrase_grammar =
        "#JSGF V1.0;\ngrammar wake;\npublic <wake> = " + config.wake_phrase + ";\n";
    if (!m.checker->set_jsgf("phrase", phrase_grammar))
      fail("voice.wake_phrase: pocketsphinx rejected '%s'", config.wake_phrase.c_str());
    const std::string phone_lm = config.model_dir + "/en-us-phone.lm.bin";
    if (!m.checker->set_phone_loop("phones", phone_lm))
      fail("pocketsphinx: cannot load the phone language model %s", phone_lm.c_str());
  }
  m.own_grammar = config.grammar.empty();
  const std::string grammar = m.own_grammar ? command_grammar() : config.grammar;
  // A grammar of the caller's own has no answers: answer mode listens to it unchanged.
  const std::string answer_grammar = m.own_grammar ? command_grammar({}, true) : grammar;
  m.decoder.set_grammars(grammar, answer_grammar);
  if (config.suppress_noise) {
    m.suppressor.emplace();
    m.clean.emplace(config.model_dir, false, true);
    m.clean->set_grammars(grammar, answer_grammar);
  }
  m.start(Mode::wake);
}

Recognizer::~Recognizer() { ps_end_utt(impl_->ps); }

std::vector<Recognition> Recognizer::feed(std::span<const int16_t> samples) {
  std::vector<Recognition> out;
  Impl& m = *impl_;
  m.raw.append(samples);
  if (m.suppressor) {
    m.suppressor->process(samples, m.cleaned_chunk);
    m.cleaned.append(m.cleaned_chunk);
  }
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
  if (m.mode != Mode::wake && m.heard_speech) {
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
