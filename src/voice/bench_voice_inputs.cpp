// The inputs of `hida bench voice` (bench_voice_inputs.hpp).
#include "bench_voice_inputs.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <random>

#include "hida/core/error.hpp"

namespace hida::voice::bench {

namespace fs = std::filesystem;

const char* noise_name(NoiseKind k) {
  switch (k) {
    case NoiseKind::white: return "white";
    case NoiseKind::pink: return "pink";
    case NoiseKind::fan: return "fan";
    case NoiseKind::babble: return "babble";
  }
  return "?";
}

namespace {
Split g_split = Split::test;
}  // namespace

void use_split(Split split) { g_split = split; }

std::vector<std::string> split_voices() {
  return g_split == Split::test
             ? std::vector<std::string>{"en-us",
                                        "en-us+m3",
                                        "en-us+f2",
                                        "en",
                                        "en-us+f4",
                                        "flite:slt",
                                        "flite:rms",
                                        "festival:kal_diphone",
                                        "festival:cmu_us_slt_arctic_hts"}
             : std::vector<std::string>{
                   "en-us+m1", "en-us+f1",  "en-gb-x-rp",  "en-us+m5",
                   "en-us+f3", "flite:awb", "flite:kal16", "festival:ked_diphone"};
}

// voices x speeds x noise seeds, in a fixed order so runs are comparable. Round r gives voice j
// the noise (j + r) mod 3, so every voice meets every noise within three rounds.
std::vector<Variant> make_variants(int n) {
  const bool test = g_split == Split::test;
  const std::vector<std::string> voices = split_voices();
  const std::vector<int> speeds = test ? std::vector<int>{150, 190} : std::vector<int>{160, 200};
  const NoiseKind noises[] = {NoiseKind::white, NoiseKind::babble, NoiseKind::fan};
  const uint64_t prime = test ? 7919 : 104729;
  std::vector<Variant> out;
  for (size_t i = 0; int(out.size()) < n; ++i) {
    const size_t round = i / voices.size(), j = i % voices.size();
    out.push_back({{voices[j], speeds[round % speeds.size()], 50},
                   (round + 1) * prime + i,
                   noises[(j + round) % 3]});
  }
  return out;
}

// The shared LibriVox recordings, each resampled to 16 kHz: the babble's talkers.
const std::vector<Audio>& babble_talkers() {
  static const std::vector<Audio> talkers = [] {
    std::vector<std::string> files;
    for (const auto& e : fs::directory_iterator(kSpeechDir + "/librivox"))
      if (e.path().extension() == ".wav") files.push_back(e.path().string());
    std::sort(files.begin(), files.end());
    std::vector<Audio> out;
    for (const auto& f : files) out.push_back(resample(read_audio(f), kCaptureRate));
    return out;
  }();
  return talkers;
}

// Synthesis of each text and style once: the same utterance is heard by several passes.
Audio synthesize_cached(const std::string& text, const SpeechStyle& style) {
  static std::mutex mu;
  static std::map<std::string, Audio> cache;
  const std::string key = style.voice + "|" + std::to_string(style.rate_wpm) + "|" + text;
  {
    std::lock_guard lock(mu);
    if (auto it = cache.find(key); it != cache.end()) return it->second;
  }
  Audio a = resample(synthesize(text, style), kCaptureRate);
  std::lock_guard lock(mu);
  return cache.emplace(key, std::move(a)).first->second;
}

// Speech of `text` at 16 kHz with `lead_s` / `tail_s` of pause around it and noise on all of it.
// `speech_end` receives the sample where the speech (not the pause) ends.
Audio render(const std::string& text, const Variant& v, const Noise& noise, double lead_s,
             double tail_s, size_t* speech_end) {
  const Audio speech = synthesize_cached(text, v.style);
  // Synthesisers pad with silence: trim to the audible part so lead/tail mean what they say.
  auto loud = [](int16_t s) { return std::abs(int(s)) > 300; };
  auto first = std::find_if(speech.samples.begin(), speech.samples.end(), loud);
  auto last = std::find_if(speech.samples.rbegin(), speech.samples.rend(), loud).base();
  Audio a;
  a.samples.assign(size_t(lead_s * kCaptureRate), 0);
  if (first < last) a.samples.insert(a.samples.end(), first, last);
  if (speech_end) *speech_end = a.samples.size();
  a.samples.resize(a.samples.size() + size_t(tail_s * kCaptureRate), 0);
  switch (noise.kind.value_or(v.noise)) {
    case NoiseKind::white: add_noise(a, noise.snr_db, v.seed, NoiseColor::white); break;
    case NoiseKind::pink: add_noise(a, noise.snr_db, v.seed, NoiseColor::pink); break;
    case NoiseKind::fan: add_noise(a, noise.snr_db, v.seed, NoiseColor::fan); break;
    case NoiseKind::babble: add_babble(a, noise.snr_db, v.seed, babble_talkers()); break;
  }
  return a;
}

// Everything that is not the wake phrase: everyday talk, near-misses of "hida" and the commands
// themselves (said without the wake word, they must not wake the headset).
std::vector<std::string> conversation_sentences() {
  std::vector<std::string> s{
      "good morning, did you sleep well",
      "could you pass me the salt please",
      "I think it is going to rain later today",
      "the bus was late again this morning",
      "what time does the shop close on sunday",
      "he did a great job with the garden",
      "we should hide a present for her birthday",
      "the cheetah is the fastest animal on land",
      "Heather is coming over for dinner tonight",
      "the leader of the team spoke first",
      "I need to feed the cat before we leave",
      "here is the letter you were waiting for",
      "she said it would be ready by noon",
      "let me know when you get home",
      "the kettle is boiling, do you want tea",
      "turn left at the end of the corridor",
      "my phone battery is almost empty",
      "can you hear the music from next door",
      "the meeting has been moved to thursday",
      "I left my keys on the kitchen table",
      "the doctor said to rest for a few days",
      "put the books back on the shelf",
      "it is colder than it was yesterday",
      "do you remember where we parked the car",
      "the train to the city leaves at eight",
      "I will call you back in five minutes",
      "have you seen my glasses anywhere",
      "the children are playing in the park",
      "he hid a coin under the cup",
      "a hidden door led to the cellar",
      "heed the warning on the sign",
      "the idea came to her in the shower",
      "media coverage of the event was huge",
      "India and China are large countries",
      "I would like a cup of coffee with milk",
      "the window in the bedroom is stuck",
      "we are out of bread and eggs",
      "she reads a book every week",
      "the weather forecast says sunshine",
      "please close the door behind you",
  };
  s.insert(s.end(), {"start", "stop", "find the chair", "where can i go", "what is around", "help",
                     "repeat"});
  std::ifstream tr(kSpeechDir + "/librivox/transcription");
  for (std::string line; std::getline(tr, line);) {
    // "text (file-id)" -> text
    if (auto p = line.rfind(" ("); p != std::string::npos) line.resize(p);
    if (!line.empty()) s.push_back(line);
  }
  return s;
}

Audio synthetic_conversation(double seconds, const Noise& noise, uint64_t seed) {
  const auto sentences = conversation_sentences();
  // festival's voices are left out of the hour of talk: at ~1 s a sentence they alone would
  // take twenty minutes to synthesise.
  auto variants = make_variants(18);
  std::erase_if(variants, [](const Variant& v) { return v.style.voice.starts_with("festival:"); });
  std::mt19937_64 rng(seed);
  Audio a;
  while (a.duration_s() < seconds) {
    const std::string& text = sentences[rng() % sentences.size()];
    Variant v = variants[rng() % variants.size()];
    v.seed = rng();
    const double pause = 0.3 + double(rng() % 1700) / 1000.0;
    Audio s = render(text, v, noise, pause, 0.0);
    a.samples.insert(a.samples.end(), s.samples.begin(), s.samples.end());
  }
  return a;
}

// Every real recording, at speeds 0.9 / 1.0 / 1.1 (resampling changes tempo and pitch, a cheap
// way to get more speakers out of few), clean and with noise.
Audio real_speech(const Noise& noise) {
  std::vector<std::string> files{kSpeechDir + "/numbers.raw", kSpeechDir + "/something.raw",
                                 kSpeechDir + "/goforward.raw"};
  for (const auto& e : fs::directory_iterator(kSpeechDir + "/librivox"))
    if (e.path().extension() == ".wav") files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  Audio all;
  uint64_t seed = 11;
  for (double speed : {1.0, 0.9, 1.1})
    for (bool noisy : {false, true})
      for (const std::string& f : files) {
        Audio a = resample(read_audio(f), kCaptureRate);
        Audio s = resample(Audio{int(std::lround(kCaptureRate * speed)), a.samples}, kCaptureRate);
        s.rate = kCaptureRate;
        if (noisy) {
          // Babble from the same reader would be the recording itself: white or fan instead.
          const NoiseKind k = noise.kind.value_or(seed % 2 ? NoiseKind::fan : NoiseKind::white);
          add_noise(s, noise.snr_db, ++seed,
                    k == NoiseKind::pink  ? NoiseColor::pink
                    : k == NoiseKind::fan ? NoiseColor::fan
                                          : NoiseColor::white);
        }
        all.samples.insert(all.samples.end(), s.samples.begin(), s.samples.end());
        all.samples.insert(all.samples.end(), kCaptureRate / 2, 0);
      }
  return all;
}

std::vector<WakeClip> wake_clips(const std::string& phrase, int n, const Noise& noise) {
  std::vector<WakeClip> clips;
  for (const Variant& v : make_variants(n)) {
    // Alone, and run on into a command as people say it.
    const bool alone = clips.size() % 2 == 0;
    size_t end = 0;
    Audio a = render(alone ? phrase : phrase + ", find the chair", v, noise, 1.0, 1.0, &end);
    clips.push_back({std::move(a), end, alone});
  }
  return clips;
}

}  // namespace hida::voice::bench
