// HIDA's voice: audio in (ALSA capture or a file), wake word + command grammar (pocketsphinx),
// speech out (espeak-ng + earcons, interruptible, on ALSA or into a WAV file), and the dialogue
// state machine that turns events into actions. The state machine is pure logic (no threads, no
// clocks: every event carries its time), so the daemon's main thread owns it and tests drive it
// directly; the audio threads (Listener, Speaker, ButtonWatcher) only produce events and execute
// actions.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "hida/core/settings.hpp"

struct sf_private_tag;         // libsndfile's SNDFILE (WavFileSink)
struct SpeexPreprocessState_;  // speexdsp's SpeexPreprocessState (NoiseSuppressor)
struct SpeexEchoState_;        // speexdsp's SpeexEchoState (EchoCanceller)

namespace hida::voice {

inline constexpr int kCaptureRate = 16000;  // what the recogniser's acoustic model expects

// ---------------------------------------------------------------------------------------------
// Audio buffers and files

struct Audio {
  int rate = kCaptureRate;
  std::vector<int16_t> samples;  // mono
  double duration_s() const { return rate > 0 ? double(samples.size()) / rate : 0.0; }
};

// `.raw` = headerless 16 kHz mono s16le (the CMU Sphinx convention); anything else is read with
// libsndfile (WAV, FLAC, ...), mixed to mono. Throws hida::Error naming the file.
Audio read_audio(const std::string& path);
void write_wav(const std::string& path, const Audio& audio);
// Band-limited (windowed-sinc) resampling.
Audio resample(const Audio& audio, int rate);
// RMS level in dB relative to full scale; -inf for silence.
double rms_dbfs(std::span<const int16_t> samples);
// Adds Gaussian noise at `snr_db` below the signal's active speech level (its RMS over the 20 ms
// blocks within 30 dB of the loudest), deterministic per seed: white (flat, the harshest for a
// recogniser), pink (-3 dB/octave, closer to room noise) or fan (a darker rush and the hum of
// its motor at 50 or 60 Hz with harmonics). Used by the benchmark and tests.
enum class NoiseColor { white, pink, fan };
void add_noise(Audio& audio, double snr_db, uint64_t seed, NoiseColor color = NoiseColor::white);
// Babble at `snr_db`, measured as add_noise does: `voices` talkers, each one of `talkers` (16 kHz
// recordings, resampled by the caller) from a random point, looped, summed.
void add_babble(Audio& audio, double snr_db, uint64_t seed, std::span<const Audio> talkers,
                int voices = 4);

// Echo cancellation for barge-in (speexdsp's adaptive MDF filter): HIDA's own speech, as it went
// to the headset, is taken out of the microphone, so that "stop" is heard while HIDA talks. The
// microphone and the reference are the same stretch of time at 16 kHz; the filter learns the
// path between them (delay, level, the headset's coupling) up to `tail_ms` long. Output sample i
// is input sample i (no delay); a partial 10 ms frame waits for the next call.
class EchoCanceller {
 public:
  explicit EchoCanceller(int tail_ms = 128);
  ~EchoCanceller();
  EchoCanceller(const EchoCanceller&) = delete;
  EchoCanceller& operator=(const EchoCanceller&) = delete;
  // Appends to `out` (cleared first) the cleaned microphone for every complete frame; `mic` and
  // `played` must have the same length (played: zeros while HIDA is silent).
  void process(std::span<const int16_t> mic, std::span<const int16_t> played,
               std::vector<int16_t>& out);

 private:
  ::SpeexEchoState_* state_;
  std::vector<int16_t> mic_, played_;  // a partial frame of each
};

// Streaming noise suppression for 16 kHz speech (speexdsp's preprocessor, denoising only):
// noise is lowered, speech kept. Output sample i is input sample i, given once the input is
// delay_samples() past it (in 20 ms frames).
class NoiseSuppressor {
 public:
  // max_attenuation_db: the most noise is lowered by (more distorts speech more).
  explicit NoiseSuppressor(int max_attenuation_db = 15);
  ~NoiseSuppressor();
  NoiseSuppressor(const NoiseSuppressor&) = delete;
  NoiseSuppressor& operator=(const NoiseSuppressor&) = delete;
  // Appends to `out` (cleared first) every sample that is complete after `in`.
  void process(std::span<const int16_t> in, std::vector<int16_t>& out);
  static size_t delay_samples();

 private:
  ::SpeexPreprocessState_* state_;
  std::vector<int16_t> pending_;
  int64_t frames_ = 0;
};

// ---------------------------------------------------------------------------------------------
// Commands: one vocabulary, two doors. The JSGF grammar the recogniser uses and the text parser
// `hidactl` uses are generated from the same tables, so a spoken command and its typed twin
// become the same UserCommand.

enum class CommandKind {
  unknown,
  start_scan,
  stop,
  find,
  obstacles,
  set_range,
  repeat,
  more,
  brief,
  normal,
  detailed,
  metres,  // distances in metres, feet or steps ("in feet"; typed "set units feet")
  feet,
  steps,
  louder,
  quieter,
  faster,
  slower,
  set_rate,
  help,
  yes,
  no,
};
const char* command_name(CommandKind kind);

struct UserCommand {
  CommandKind kind = CommandKind::unknown;
  int class_index = -1;  // find: index into hida::kClasses
  double range_m = 0.0;  // set_range
  int rate_wpm = 0;      // set_rate (typed only: "set rate 200"; spoken, "faster" and "slower")
  bool operator==(const UserCommand&) const = default;
};

// Case, punctuation and digits are forgiven ("Find the Couch!", "set range 3 m"); anything the
// grammar cannot say gives CommandKind::unknown.
UserCommand parse_command(std::string_view text);
// JSGF text of the command grammar (public rule <command>); with `except`, every way of saying
// that command is left out (its rivals: what the recogniser weighs a heard command against).
// `answers` adds "yes" and "no" (a confirmation's answer grammar).
std::string command_grammar(const UserCommand& except = {}, bool answers = false);
// One phrase per distinct way the grammar can be said, modulo optional words (the benchmark
// synthesises each): every simple command, find + every object word, set range + every number.
std::vector<std::string> command_phrases();

// ---------------------------------------------------------------------------------------------
// Recognition (pocketsphinx 5prealpha): keyword spotting for the wake phrase, a JSGF search for
// the command that follows it. Not thread-safe: one Recognizer per audio-in thread.

// The voice section of config/hida.yaml: what the recogniser, the dialogue and the speaker are
// built from (RecognizerOptions::from, DialogueOptions::from), and the defaults of both.
struct Settings {
  std::string wake_phrase = "okay hida";  // chosen by `hida bench voice --sweep`
  double wake_threshold = 1e-20;
  double wake_check = -100;  // RecognizerOptions::wake_check; -100 = no check
  std::string capture_device = "default";
  std::string playback_device = "default";
  std::string button_device = "";  // /dev/input/event* of the headset, "" = none
  double volume = 1.0;
  int speech_rate_wpm = 175;
  double listen_timeout_s = 5.0;  // waiting for a command after the wake word
  double scan_duration_s = 20.0;  // a scan ends after this long, or when coverage is complete
  double confirm_margin = 0.0;    // DialogueOptions::confirm_margin; chosen on the tune split of
                                  // `hida bench voice` (its calibration table)
};
settings::Section settings_section(Settings& s);

struct RecognizerOptions {
  std::string model_dir = "/usr/share/pocketsphinx/model/en-us";
  std::string wake_phrase = Settings{}.wake_phrase;
  double wake_threshold = Settings{}.wake_threshold;
  // Wake check: each spotted wake phrase is decoded again, as the phrase and as any phones; a
  // hit whose log-likelihood ratio per frame is below this is not a wake (-inf: every hit is, but
  // each is scored). None: no check (the default: it has not yet earned its latency, see
  // config/hida.yaml).
  std::optional<double> wake_check;
  std::string grammar;  // JSGF text; empty = command_grammar()
  double command_timeout_s =
      Settings{}.listen_timeout_s;  // no speech after the wake word = no command
  bool suppress_noise = true;       // commands: decode again on noise-suppressed audio

  // The voice settings' wake phrase, threshold, check (-100 or less: none) and timeout.
  static RecognizerOptions from(const Settings& settings);
};

struct Recognition {
  enum class Kind { wake, command, no_command } kind;
  double time_s = 0;  // stream time of the decision (wake: ~0.1 s after the phrase; command:
                      // when the pause after it closed the utterance)
  std::string words;  // command: the grammar's words
  double score = 0;   // wake / command: the decoder's path score (natural log, higher = better)
  double check = 0;   // wake: the wake check's log-likelihood ratio per frame (<= ~0; 0 unchecked)
  // command: how much better the words fit than the best rival command (natural-log
  // likelihood; Recognizer::Impl::rival_margin); <= 0 = unsure, infinity = no rival fits at all
  // or the grammar is not HIDA's
  double margin = std::numeric_limits<double>::infinity();
};

class Recognizer {
 public:
  enum class Mode { wake, command, answer };
  explicit Recognizer(const RecognizerOptions& config);
  ~Recognizer();
  Recognizer(const Recognizer&) = delete;
  Recognizer& operator=(const Recognizer&) = delete;

  // Feeds 16 kHz mono samples; returns what was recognised in them, in order. After a wake the
  // recogniser listens for a command by itself; after a command (or its timeout) for the wake.
  std::vector<Recognition> feed(std::span<const int16_t> samples);
  // End of stream: decodes what is pending (a command still being spoken).
  std::vector<Recognition> finish();
  // ListenForCommand (headset button) / ListenForWake (dialogue timeout) / ListenForAnswer (a
  // confirmation question: the commands, "yes" and "no").
  void set_mode(Mode mode);
  Mode mode() const;
  double stream_time_s() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// ---------------------------------------------------------------------------------------------
// Speech synthesis and earcons

// The speaking rates espeak-ng is asked for (voice.speech_rate_wpm, "faster", "set rate").
inline constexpr int kMinRateWpm = 80, kMaxRateWpm = 450;

struct SpeechStyle {
  // espeak-ng voice, optionally "+variant" (e.g. "en-us+f3"); "flite:NAME" (flite -lv) or
  // "festival:NAME" (a folder under /usr/share/festival/voices) for those synthesisers.
  std::string voice = "en-us";
  int rate_wpm = 175;
  int pitch = 50;  // 0..100
};
// Speech to memory at the synthesiser's native rate, by a fresh process of it: the same text
// and style always give the same samples. Thread-safe.
Audio synthesize(std::string_view text, const SpeechStyle& style = {});
// Throws hida::Error unless the synthesiser has the voice ("en-us", "en-us+f2", "flite:slt", ...).
void check_voice(const std::string& voice);

// more: an answer was cut at the word budget and "more" holds the rest.
// beacon: the short tick that points the way after a find (Speaker::set_beacon).
enum class Earcon { listening, scan_start, scan_done, error, more, beacon };
inline constexpr std::array kEarcons{Earcon::listening, Earcon::scan_start, Earcon::scan_done,
                                     Earcon::error,     Earcon::more,       Earcon::beacon};
const char* earcon_name(Earcon earcon);
Audio make_earcon(Earcon earcon, int rate);

// ---------------------------------------------------------------------------------------------
// Audio out: a sink (ALSA or a WAV file) and the speaker thread that plays a priority queue on it.

class AudioSink {
 public:
  virtual ~AudioSink() = default;
  virtual int rate() const = 0;
  // 1 (mono) or 2 (stereo; bone-conduction headsets are): write() takes interleaved frames.
  virtual int channels() const { return 1; }
  // Blocks until the device has taken the samples (ALSA paces playback this way).
  virtual void write(std::span<const int16_t> samples) = 0;
  // Barge-in: discard whatever the device still has buffered.
  virtual void drop() = 0;
  // Let buffered audio play out (end of an utterance).
  virtual void drain() = 0;
};
// ALSA playback, s16 in stereo (mono where the device has one channel), at the rate the device
// accepts nearest to `rate`. Throws hida::Error.
std::unique_ptr<AudioSink> open_alsa_playback(const std::string& device, int rate = kCaptureRate);
// Streams what is written to a WAV file whose header is kept valid after every write, so a
// long-running daemon holds none of it in memory and a crash keeps what was said. Throws
// hida::Error when the file cannot be opened or written.
class WavFileSink : public AudioSink {
 public:
  WavFileSink(const std::string& path, int rate, int channels = 1);
  ~WavFileSink() override;
  WavFileSink(const WavFileSink&) = delete;
  WavFileSink& operator=(const WavFileSink&) = delete;
  int rate() const override { return rate_; }
  int channels() const override { return channels_; }
  void write(std::span<const int16_t> samples) override;
  void drop() override {}
  void drain() override {}

 private:
  std::string path_;
  int rate_, channels_;
  ::sf_private_tag* file_ = nullptr;
};
// Discards everything (no headset): speech is only logged, and nothing accumulates.
class NullSink final : public AudioSink {
 public:
  explicit NullSink(int rate) : rate_(rate) {}
  int rate() const override { return rate_; }
  void write(std::span<const int16_t>) override {}
  void drop() override {}
  void drain() override {}

 private:
  int rate_;
};

enum class Priority { normal, urgent };  // urgent (obstacle warnings, earcons) cut the queue

class Speaker {
 public:
  Speaker(std::unique_ptr<AudioSink> sink, SpeechStyle style, double volume = 1.0);
  ~Speaker();
  Speaker(const Speaker&) = delete;
  Speaker& operator=(const Speaker&) = delete;

  void say(std::string text, Priority priority = Priority::normal);
  void play(Earcon earcon, Priority priority = Priority::urgent);
  // Barge-in: the current sound stops within one period (~20 ms) and the queue is emptied.
  void stop_all();
  // Gain on every sample, clamped to [0.05, 2]; louder/quieter scale it.
  void set_volume(double volume);
  double volume() const;
  // Words per minute of the utterances synthesised from now on, clamped to [kMinRateWpm, kMaxRateWpm].
  void set_rate(int wpm);
  int rate() const;
  // The beacon: one Earcon::beacon tick every `interval_s` (at least 0.1 s), panned from -1 (all
  // left) to 1 (all right) on a stereo sink, until stop_beacon(). Call it again as the wearer
  // turns; the next tick takes the new pan. Ticks sound only while nothing else is queued or
  // playing, and neither count as playing (idle()) nor end as speech done (on_idle).
  void set_beacon(double pan, double interval_s);
  void stop_beacon();
  uint64_t beacon_ticks() const;  // ticks played since construction
  // Called on the audio-out thread each time the queue runs empty after playing something
  // (the dialogue's "speech done"). Set it before the first say().
  void set_on_idle(std::function<void()> on_idle);
  // True when nothing is queued or playing.
  bool idle() const;
  bool wait_idle(std::chrono::milliseconds timeout) const;
  // Items dropped because the queue was full (it holds at most 16).
  uint64_t dropped() const;
  // Seconds the sound being played has made no progress (a hung audio device); 0 when idle.
  double stalled_s() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// ---------------------------------------------------------------------------------------------
// Audio in: a source (ALSA capture or a file) and the listener thread that feeds the recogniser.

class AudioSource {
 public:
  enum class Status { ok, timeout, end, fault };
  virtual ~AudioSource() = default;
  // Reads up to out.size() 16 kHz mono samples; `n` says how many came.
  virtual Status read(std::span<int16_t> out, size_t& n, std::chrono::milliseconds timeout) = 0;
  virtual std::string last_fault() const = 0;
};
// ALSA capture at 16 kHz mono; recovers overruns itself (snd_pcm_recover) and reports device
// loss as Status::fault. Throws hida::Error when the device cannot be opened.
std::unique_ptr<AudioSource> open_alsa_capture(const std::string& device);
// A file as a source; `realtime` paces it like a microphone (replay), else as fast as read.
std::unique_ptr<AudioSource> open_file_capture(const std::string& path, bool realtime);

struct ListenerStatus {
  enum class Kind { fault, reconnected, end } kind;
  std::string detail;
};

class Listener {
 public:
  using Opener = std::function<std::unique_ptr<AudioSource>()>;  // may throw hida::Error
  // Starts the audio-in thread. On a fault it reopens the source with back-off (0.2 s doubling
  // up to `reconnect_max_s`). Callbacks run on the audio-in thread and must not block.
  Listener(Opener open, const RecognizerOptions& config,
           std::function<void(const Recognition&)> on_recognition,
           std::function<void(const ListenerStatus&)> on_status, double reconnect_max_s = 5.0);
  ~Listener();
  Listener(const Listener&) = delete;
  Listener& operator=(const Listener&) = delete;
  void listen_for_command();
  void listen_for_wake();
  void listen_for_answer();
  // Seconds since the audio-in thread last came round its loop (reads time out after 200 ms;
  // a reconnect back-off sleeps at most reconnect_max_s).
  double stalled_s() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The headset's play/pause key (KEY_PLAYPAUSE, KEY_PLAYCD, KEY_MEDIA from a Linux input event
// device) as a second wake trigger. Reopens the device with back-off when it disappears.
class ButtonWatcher {
 public:
  ButtonWatcher(std::string device, std::function<void()> on_press, double reconnect_max_s = 5.0);
  ~ButtonWatcher();
  ButtonWatcher(const ButtonWatcher&) = delete;
  ButtonWatcher& operator=(const ButtonWatcher&) = delete;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// ---------------------------------------------------------------------------------------------
// The dialogue state machine (see the transition table in src/voice/dialogue.cpp).

enum class State { idle, listening, confirming, scanning, processing, ready, answering, error };
const char* state_name(State state);

struct Event {
  enum class Kind {
    wake,         // wake phrase heard or headset button (`button` = true)
    command,      // a command: spoken (after a wake) or typed (hidactl, any state)
    coverage,     // scan coverage from tracking: `value` = share of the 12 sectors seen
    scan_result,  // perception finished: `ok`, `text` = spoken summary (or the failure)
    answer,       // a query's answer: `text`, `priority`, `more`
    speech_done,  // the speaker's queue ran empty
    fault,        // a component failed: `text` says what, for the wearer
    tick,         // time passes (the daemon ticks at least every 100 ms)
  } kind;
  double t = 0;  // seconds, any monotonic origin
  UserCommand command{};
  bool spoken = false;  // command: came from the recogniser
  bool button = false;  // wake: from the headset button
  double value = 0;
  bool ok = true;
  std::string text{};
  Priority priority = Priority::normal;
  double margin = std::numeric_limits<double>::infinity();  // spoken command: Recognition::margin
  bool more = false;  // answer: cut at the word budget, "more" says the rest (Earcon::more)
};

struct Action {
  enum class Kind {
    speak,               // text, priority
    earcon,              // earcon
    stop_speech,         // barge-in
    stop_guiding,        // "stop" with nothing to cancel: the beacon after a find ends
    listen_for_command,  // recogniser: switch to the command grammar now (button wake)
    listen_for_wake,     // recogniser: back to the wake phrase
    listen_for_answer,   // recogniser: the commands, "yes" and "no" (a question was asked)
    start_scan,
    stop_scan,      // value = 1: keep the map and process it; 0: discard
    run_query,      // command (find / obstacles / more)
    set_range,      // value (metres)
    set_verbosity,  // text: "brief" | "normal" | "detailed"
    set_units,      // text: "metres" | "feet" | "steps"
    change_volume,  // value: gain factor
    set_rate,       // value: words per minute, within [kMinRateWpm, kMaxRateWpm]
    change_rate,    // value: words per minute to add (negative: slower)
  } kind;
  std::string text{};
  Priority priority = Priority::normal;
  Earcon earcon = Earcon::listening;
  UserCommand command{};
  double value = 0;
  bool operator==(const Action&) const = default;
};
const char* action_name(Action::Kind kind);

struct DialogueOptions {
  double listen_timeout_s = Settings{}.listen_timeout_s;  // listening: no command after the wake
  double scan_max_s = Settings{}.scan_duration_s;  // scanning: stop and process what was seen
  double keep_turning_s = 4.0;         // scanning: no new sector for this long = "keep turning"
  double processing_timeout_s = 30.0;  // processing: perception never answered = error
  double answer_timeout_s = 20.0;      // answering: no answer / speech done = back to ready
  double ready_timeout_s = 300.0;      // ready: quiet for this long = idle (the scene is kept)
  double error_timeout_s = 3.0;        // error: then idle
  // A spoken command heard with a rival margin (Recognition::margin) below this is asked back
  // ("Find the desk?") before it is acted on; "stop" never is. A negative margin means a rival
  // command fitted the audio better than the words heard (the first search pruned it).
  double confirm_margin = Settings{}.confirm_margin;
  double confirm_timeout_s = 8.0;                    // confirming: no answer this long = cancelled
  std::string wake_phrase = Settings{}.wake_phrase;  // named by the help text

  // The voice settings' listen timeout, scan duration, wake phrase and confirmation margin.
  static DialogueOptions from(const Settings& settings);
};

class Dialogue {
 public:
  explicit Dialogue(DialogueOptions config = {});
  std::vector<Action> handle(const Event& event);
  State state() const { return state_; }
  // The state a listening dialogue returns to.
  State resume_state() const { return resume_; }
  bool has_scene() const { return has_scene_; }
  // When the next tick can change something (infinity when nothing waits).
  double deadline() const;
  // Whether a command event would be asked back before it is acted on: spoken, a rival margin
  // under confirm_margin, and neither "stop" nor unknown (an answer "yes" or "no" under the
  // margin is asked again).
  bool needs_confirmation(const Event& e) const;

 private:
  State step(State s, const Event& e, std::vector<Action>& out);  // the transition table
  State on_command(State s, const Event& e, std::vector<Action>& out);
  // A command after a wake or in answer to a question: acted on, or asked back when unsure.
  void on_heard(const Event& e, std::vector<Action>& out);
  void on_answer(const Event& e, std::vector<Action>& out);
  void ask(const Event& e, std::vector<Action>& out);
  void end_listening(std::vector<Action>& out);  // back to `resume_`, the recogniser to the wake
  State enter(State s, double t);
  void speak(std::vector<Action>& out, std::string text, Priority p = Priority::normal);

  DialogueOptions config_;
  State state_ = State::idle;
  State resume_ = State::idle;
  double deadline_ = std::numeric_limits<double>::infinity();         // of state_
  double resume_deadline_ = std::numeric_limits<double>::infinity();  // of resume_ while listening
  bool has_scene_ = false;
  double coverage_ = 0;
  double coverage_progress_t_ = 0;  // when coverage last grew (or the scan started)
  double scan_end_t_ = 0;           // scanning: when scan_max_s runs out
  bool said_half_way_ = false;
  UserCommand pending_;  // confirming: the command asked back
  std::string last_spoken_;
};

// The grammar's words for `command` ("find the chair", "set range four meters"), for asking it
// back; "" for the typed-only and unknown ones.
std::string command_words(const UserCommand& command);

}  // namespace hida::voice
