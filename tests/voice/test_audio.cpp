// Audio files, resampling, synthesis and earcons.
#include <numbers>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "shared_data.hpp"
#include "hida/core/error.hpp"
#include "hida/voice/voice.hpp"

using namespace hida::voice;
namespace fs = std::filesystem;

namespace {

std::string tmp(const std::string& name) {
  fs::create_directories(HIDA_TEST_TMP);
  return std::string(HIDA_TEST_TMP) + "/" + name;
}

Audio tone(double hz, double seconds, int rate) {
  Audio a;
  a.rate = rate;
  for (int i = 0; i < int(seconds * rate); ++i)
    a.samples.push_back(int16_t(10000 * std::sin(2 * std::numbers::pi * hz * i / rate)));
  return a;
}

// Dominant frequency by zero crossings (enough for a pure tone).
double zero_crossing_hz(const Audio& a) {
  int crossings = 0;
  for (size_t i = 1; i < a.samples.size(); ++i)
    crossings += (a.samples[i - 1] < 0) != (a.samples[i] < 0);
  return crossings / 2.0 / a.duration_s();
}

}  // namespace

TEST(Audio, WavRoundTrip) {
  const Audio a = tone(440, 0.5, 22050);
  write_wav(tmp("tone.wav"), a);
  const Audio b = read_audio(tmp("tone.wav"));
  EXPECT_EQ(b.rate, 22050);
  EXPECT_EQ(b.samples, a.samples);
}

TEST(Audio, RealRawRecordingReads) {
  HIDA_REQUIRE_SHARED_DATA("speech_cmusphinx");
  const Audio a = read_audio(std::string(HIDA_SHARED_DIR) + "/data/speech_cmusphinx/goforward.raw");
  EXPECT_EQ(a.rate, 16000);
  EXPECT_NEAR(a.duration_s(), 2.8, 0.1);  // PROVENANCE.md
  EXPECT_GT(rms_dbfs(a.samples), -40);
}

TEST(Audio, ARawPathToADeviceIsRefusedNotReadForever) {
  const std::string zero = tmp("zero.raw");
  std::filesystem::remove(zero);
  std::filesystem::create_symlink("/dev/zero", zero);
  try {
    read_audio(zero);
    FAIL() << "/dev/zero was read";
  } catch (const hida::Error& e) {
    EXPECT_NE(std::string(e.what()).find("zero.raw: not a regular file"), std::string::npos)
        << e.what();
  }
}

TEST(Audio, BadFilesNameTheFile) {
  EXPECT_THROW(read_audio(tmp("missing.wav")), hida::Error);
  {
    std::ofstream f(tmp("junk.wav"));
    f << "RIFF\x10\0\0\0WAVEfmt garbage";
  }
  try {
    read_audio(tmp("junk.wav"));
    FAIL() << "no error";
  } catch (const hida::Error& e) {
    EXPECT_NE(std::string(e.what()).find("junk.wav"), std::string::npos);
  }
  // A WAV cut mid-data reads what is there, no crash.
  write_wav(tmp("full.wav"), tone(440, 1.0, 16000));
  fs::resize_file(tmp("full.wav"), 44 + 3000);
  EXPECT_LE(read_audio(tmp("full.wav")).samples.size(), 1500u);
}

TEST(Audio, ResampleKeepsPitchAndLength) {
  const Audio a = tone(440, 1.0, 22050);
  const Audio b = resample(a, 16000);
  EXPECT_EQ(b.rate, 16000);
  EXPECT_NEAR(b.duration_s(), 1.0, 0.001);
  EXPECT_NEAR(zero_crossing_hz(b), 440, 3);
  EXPECT_NEAR(rms_dbfs(b.samples), rms_dbfs(a.samples), 0.2);
  // Above the new Nyquist: filtered out, not aliased down.
  const Audio high = resample(tone(10000, 1.0, 22050), 16000);
  EXPECT_LT(rms_dbfs(high.samples), rms_dbfs(a.samples) - 30);
}

TEST(Audio, NoiseHitsTheRequestedSnr) {
  Audio a = tone(300, 2.0, 16000);
  const double before = rms_dbfs(a.samples);
  Audio noisy = a;
  add_noise(noisy, 10, 1);
  std::vector<int16_t> diff(a.samples.size());
  for (size_t i = 0; i < diff.size(); ++i) diff[i] = int16_t(noisy.samples[i] - a.samples[i]);
  EXPECT_NEAR(before - rms_dbfs(diff), 10, 0.3);
  // Pink: same level, more energy low than high (first difference = high-pass).
  Audio silence{16000, std::vector<int16_t>(32000, 0)};
  Audio white = silence, pink = silence;
  add_noise(white, -50, 2, NoiseColor::white);  // relative to the faint floor used for silence
  add_noise(pink, -50, 2, NoiseColor::pink);
  EXPECT_NEAR(rms_dbfs(white.samples), rms_dbfs(pink.samples), 0.3);
  auto hf = [](const Audio& a) {
    std::vector<int16_t> d(a.samples.size() - 1);
    for (size_t i = 0; i + 1 < a.samples.size(); ++i)
      d[i] = int16_t((a.samples[i + 1] - a.samples[i]) / 2);
    return rms_dbfs(d);
  };
  EXPECT_LT(hf(pink) - rms_dbfs(pink.samples), hf(white) - rms_dbfs(white.samples) - 6);
}

// The bench's other noises: a fan is darker than white noise and hums at the mains frequency;
// babble is speech (its level follows the talkers' syllables), both at the requested SNR.
TEST(Audio, FanAndBabbleHitTheRequestedSnr) {
  const Audio a = tone(300, 2.0, 16000);
  const double before = rms_dbfs(a.samples);
  Audio talker =
      resample(synthesize("the kettle is boiling, do you want tea", {"en-us", 175, 50}), 16000);
  for (int kind = 0; kind < 2; ++kind) {
    Audio noisy = a;
    if (kind == 0) add_noise(noisy, 10, 3, NoiseColor::fan);
    else add_babble(noisy, 10, 3, std::span<const Audio>(&talker, 1));
    std::vector<int16_t> diff(a.samples.size());
    for (size_t i = 0; i < diff.size(); ++i) diff[i] = int16_t(noisy.samples[i] - a.samples[i]);
    EXPECT_NEAR(before - rms_dbfs(diff), 10, 0.5) << kind;
    if (kind == 0) {
      std::vector<int16_t> d(diff.size() - 1);  // first difference: the high band
      for (size_t i = 0; i + 1 < diff.size(); ++i) d[i] = int16_t((diff[i + 1] - diff[i]) / 2);
      EXPECT_LT(rms_dbfs(d), rms_dbfs(diff) - 15);
    }
  }
  Audio none = a;
  EXPECT_THROW(add_babble(none, 10, 1, {}), hida::Error);
}

TEST(Speech, SynthesisIsNonSilentAndAsLongAsExpected) {
  const std::string text = "The chair is at two o'clock, three meters away.";  // 9 words
  SpeechStyle style;
  style.rate_wpm = 175;
  const Audio a = synthesize(text, style);
  EXPECT_EQ(a.rate, 22050);
  EXPECT_GT(rms_dbfs(a.samples), -30);
  // 9 words at 175 wpm = 3.1 s of words; espeak adds pauses at commas and ends.
  EXPECT_GT(a.duration_s(), 2.0);
  EXPECT_LT(a.duration_s(), 5.0);
  style.rate_wpm = 350;
  EXPECT_LT(synthesize(text, style).duration_s(), a.duration_s() * 0.75);  // the rate matters
  style.voice = "no-such-voice";  // espeak-ng's program would speak Norwegian
  EXPECT_THROW(synthesize(text, style), hida::Error);
  EXPECT_THROW(check_voice("no-such-voice"), hida::Error);
  EXPECT_NO_THROW(check_voice("en-us+f2"));
}

// flite's and festival's voices (the bench's other synthesisers): speech, at the rate asked
// for, and a clear error for a voice they lack.
TEST(Speech, FliteAndFestivalVoicesSpeakAtTheRateAskedFor) {
  for (const char* voice : {"flite:slt", "festival:kal_diphone"}) {
    SpeechStyle style{voice, 175, 50};
    const Audio a = synthesize("find the chair", style);
    EXPECT_EQ(a.rate, 16000) << voice;
    EXPECT_GT(rms_dbfs(a.samples), -30) << voice;
    EXPECT_GT(a.duration_s(), 0.5) << voice;
    style.rate_wpm = 350;
    EXPECT_LT(synthesize("find the chair", style).duration_s(), a.duration_s() * 0.75) << voice;
  }
  EXPECT_THROW(check_voice("flite:no-such-voice"), hida::Error);
  EXPECT_THROW(check_voice("festival:no_such_voice"), hida::Error);
}

// The bench's figures and the speaker's timing rest on this: what was said before (another
// voice, another rate) does not change how a phrase sounds.
TEST(Speech, SynthesisIsReproducibleWhateverCameBefore) {
  const SpeechStyle f2{"en-us+f2", 190, 50}, f4{"en-us+f4", 150, 60};
  const Audio first = synthesize("okay hida", f2);
  const Audio other = synthesize("set range ten meters", f4);
  const Audio again = synthesize("okay hida", f2);
  synthesize("good morning", {"en", 150, 50});
  const Audio third = synthesize("okay hida", f2);
  ASSERT_GT(first.samples.size(), 5000u);
  EXPECT_EQ(first.samples, again.samples);
  EXPECT_EQ(first.samples, third.samples);
  EXPECT_EQ(other.samples, synthesize("set range ten meters", f4).samples);
  EXPECT_NE(first.samples, synthesize("okay hida", f4).samples);  // the style still matters
}

TEST(Speech, EarconsAreShortDistinctAndClickFree) {
  std::vector<Audio> all;
  for (Earcon e : kEarcons) {
    const Audio a = make_earcon(e, 16000);
    // The beacon is a tick that repeats up to four times a second; the others are cues.
    EXPECT_GT(a.duration_s(), e == Earcon::beacon ? 0.02 : 0.1) << earcon_name(e);
    EXPECT_LT(a.duration_s(), e == Earcon::beacon ? 0.05 : 0.5) << earcon_name(e);
    EXPECT_GT(rms_dbfs(a.samples), -20);
    EXPECT_LT(std::abs(a.samples.front()), 200);  // ramps in and out
    EXPECT_LT(std::abs(a.samples.back()), 200);
    for (const Audio& b : all) EXPECT_NE(a.samples, b.samples);
    all.push_back(a);
  }
}

namespace {

// SNR of `out` against `clean`, sample for sample.
double snr_db(const Audio& clean, const std::vector<int16_t>& out) {
  double s = 0, e = 0;
  for (size_t i = 0; i < std::min(clean.samples.size(), out.size()); ++i) {
    const double c = clean.samples[i], d = out[i];
    s += c * c;
    e += (d - c) * (d - c);
  }
  return 10 * std::log10(s / std::max(e, 1e-9));
}

Audio spoken_sentence() {
  const Audio s =
      resample(synthesize("find the door and then tell me what is around", {"en-us", 160, 50}),
               kCaptureRate);
  Audio a;
  a.samples.assign(2 * kCaptureRate, 0);  // the noise estimate needs a pause first
  a.samples.insert(a.samples.end(), s.samples.begin(), s.samples.end());
  a.samples.resize(a.samples.size() + kCaptureRate / 2, 0);
  return a;
}

}  // namespace

TEST(NoiseSuppressor, RaisesTheSnrOfSpeechInSteadyNoise) {
  const Audio clean = spoken_sentence();
  for (NoiseColor color : {NoiseColor::white, NoiseColor::pink}) {
    Audio noisy = clean;
    add_noise(noisy, 10, 21, color);
    std::vector<int16_t> out;
    NoiseSuppressor ns;
    ns.process(noisy.samples, out);
    // Same stream, less noise: output sample i is input sample i, delay_samples() later.
    const size_t held_back = noisy.samples.size() - out.size();
    EXPECT_GE(held_back, NoiseSuppressor::delay_samples());
    EXPECT_LT(held_back, 2 * NoiseSuppressor::delay_samples());
    const double before = snr_db(clean, noisy.samples), after = snr_db(clean, out);
    EXPECT_GT(after, before + 2.5) << "colour " << int(color);
  }
}

TEST(NoiseSuppressor, LeavesQuietSpeechAlone) {
  const Audio clean = spoken_sentence();
  Audio noisy = clean;
  add_noise(noisy, 40, 22);
  std::vector<int16_t> out, part;
  NoiseSuppressor ns;
  // Fed in uneven chunks, as audio arrives.
  for (size_t i = 0; i < noisy.samples.size(); i += 333) {
    ns.process({noisy.samples.data() + i, std::min<size_t>(333, noisy.samples.size() - i)}, part);
    out.insert(out.end(), part.begin(), part.end());
  }
  EXPECT_GT(snr_db(clean, out), 33);  // speech is not mistaken for noise
}

// HIDA's sentence reaches the microphone delayed, quieter and with a short tail, while the wearer
// says "stop": the canceller takes out the echo and keeps the wearer's word.
TEST(EchoCanceller, RemovesHidasOwnSpeechAndKeepsTheWearers) {
  Audio played = spoken_sentence();  // HIDA, as it went to the headset: a sentence, then again
  const size_t first_sentence = played.samples.size();
  played.samples.insert(played.samples.end(), played.samples.begin(), played.samples.end());
  const Audio stop = resample(synthesize("stop", {"en-us+f3", 150, 60}), kCaptureRate);
  const size_t said_at = played.samples.size() - stop.samples.size() - kCaptureRate;
  std::vector<double> echo(played.samples.size(), 0.0);
  for (size_t i = 0; i < echo.size(); ++i)  // 5 ms late at half the level, a 2 ms tail
    for (auto [delay, gain] : {std::pair{80, 0.5}, std::pair{112, 0.15}})
      if (i >= size_t(delay)) echo[i] += gain * played.samples[i - size_t(delay)];
  std::vector<int16_t> mic(echo.size()), wearer(echo.size(), 0);
  for (size_t i = 0; i < stop.samples.size(); ++i) wearer[said_at + i] = stop.samples[i];
  for (size_t i = 0; i < mic.size(); ++i) mic[i] = int16_t(std::lround(echo[i]) + wearer[i]);

  EchoCanceller aec;
  std::vector<int16_t> out, part;
  for (size_t i = 0; i < mic.size(); i += 333) {  // uneven chunks, as audio arrives
    const size_t n = std::min<size_t>(333, mic.size() - i);
    aec.process({mic.data() + i, n}, {played.samples.data() + i, n}, part);
    out.insert(out.end(), part.begin(), part.end());
  }
  ASSERT_GE(out.size(), mic.size() - 160);
  // After the first sentence (the filter adapting on it), up to the wearer's word: what is left
  // of the echo, against the echo itself.
  auto energy = [](const std::vector<int16_t>& x, size_t a, size_t b) {
    double e = 0;
    for (size_t i = a; i < b; ++i) e += double(x[i]) * x[i];
    return e;
  };
  const size_t from = first_sentence, to = said_at;
  ASSERT_LT(from, to);
  const double echo_db = 10 * std::log10(energy(mic, from, to) / energy(out, from, to));
  EXPECT_GT(echo_db, 15) << "echo only " << echo_db << " dB lower";
  // The wearer's word comes through: most of its energy is still there.
  std::vector<int16_t> residual(out.size());
  const size_t end = said_at + stop.samples.size();
  for (size_t i = said_at; i < end; ++i) residual[i] = int16_t(out[i] - wearer[i]);
  const double word_db =
      10 * std::log10(energy(wearer, said_at, end) / energy(residual, said_at, end));
  EXPECT_GT(word_db, 6);
  std::printf("echo %.1f dB lower; the wearer's word %.1f dB above what is left of the echo\n",
              echo_db, word_db);
  EXPECT_THROW(aec.process({mic.data(), 10}, {mic.data(), 9}, part), hida::Error);
}
