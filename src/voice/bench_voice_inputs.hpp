// The inputs of `hida bench voice`: synthetic voices and speeds (espeak-ng, flite, festival),
// noise and babble, long stretches of talk that must not wake the headset, and the shared real
// recordings. bench_voice.cpp measures the recogniser on them.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "hida/voice/voice.hpp"

namespace hida::voice::bench {

inline const std::string kSpeechDir = std::string(HIDA_SHARED_DIR) + "/data/speech_cmusphinx";
inline constexpr double kNearCleanSnrDb = 40;

// The noise a variant is heard in. Babble is the shared LibriVox reader, four times over from
// random points; fan is a darker rush with a motor's hum (add_noise).
enum class NoiseKind { white, pink, fan, babble };
const char* noise_name(NoiseKind k);

struct Variant {
  SpeechStyle style;
  uint64_t seed;
  NoiseKind noise;
};

struct Noise {
  double snr_db;
  std::optional<NoiseKind> kind;  // none: each variant's own (white, babble and fan in turn)
};

// Which voices, speeds and noise seeds: `test` is what the goals are measured on; `tune` has
// other voices, speeds and seeds, for choosing thresholds and parameters without fitting them to
// the test utterances. Both draw on espeak-ng, flite and festival (Debian's English
// synthesisers), no voice in both.
enum class Split { test, tune };
void use_split(Split split);  // which voices make_variants draws (default: test)

// n variants: voices x speeds x noise seeds, in a fixed order so runs are comparable.
std::vector<Variant> make_variants(int n);
// The shared LibriVox recordings, each resampled to 16 kHz: the babble's talkers.
const std::vector<Audio>& babble_talkers();
// Speech of `text` at 16 kHz with `lead_s` / `tail_s` of pause around it and noise on all of it.
// `speech_end` receives the sample where the speech (not the pause) ends.
Audio render(const std::string& text, const Variant& v, const Noise& noise, double lead_s,
             double tail_s, size_t* speech_end = nullptr);
// Everything that is not the wake phrase: everyday talk, near-misses of "hida" and the commands
// themselves (said without the wake word, they must not wake the headset).
std::vector<std::string> conversation_sentences();
Audio synthetic_conversation(double seconds, const Noise& noise, uint64_t seed);
// Every real recording at speeds 0.9 / 1.0 / 1.1, clean and with noise.
Audio real_speech(const Noise& noise);

struct WakeClip {
  Audio audio;
  size_t speech_end;  // where the speech ends: the wake phrase's end only when it is said alone
  bool alone;
};
// n wake phrases, alone and run on into a command, in the variants' voices and noise.
std::vector<WakeClip> wake_clips(const std::string& phrase, int n, const Noise& noise);

}  // namespace hida::voice::bench
