// Audio buffers: file I/O, resampling, levels and test noise.
#include <numbers>
#include <sndfile.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>

#include "hida/core/error.hpp"
#include "hida/core/files.hpp"
#include "hida/voice/voice.hpp"

namespace hida::voice {
namespace {

int16_t clip16(double v) {
  return static_cast<int16_t>(std::clamp(std::lround(v), -32768L, 32767L));
}

// An hour of 16 kHz mono, as read_audio allows for any file.
constexpr uint64_t kMaxRawBytes = uint64_t(3600) * 16000 * sizeof(int16_t);

// 16 kHz mono 16-bit samples. The bounded read refuses what is not a regular file (a symlink to
// /dev/zero was once read until memory ran out) and anything over an hour.
Audio read_raw(const std::string& path) {
  const std::vector<uint8_t> bytes = read_binary_file(path, kMaxRawBytes);
  Audio a;
  a.samples.resize(bytes.size() / sizeof(int16_t));
  std::memcpy(a.samples.data(), bytes.data(), a.samples.size() * sizeof(int16_t));
  return a;
}

}  // namespace

Audio read_audio(const std::string& path) {
  if (path.size() >= 4 && path.compare(path.size() - 4, 4, ".raw") == 0) return read_raw(path);
  SF_INFO info{};
  SNDFILE* f = sf_open(path.c_str(), SFM_READ, &info);
  if (!f) fail("%s: %s", path.c_str(), sf_strerror(nullptr));
  if (info.channels < 1 || info.samplerate < 1000 || info.samplerate > 384000 ||
      info.frames > int64_t(3600) * info.samplerate) {
    sf_close(f);
    fail("%s: unsupported audio (%d channels, %d Hz)", path.c_str(), info.channels,
         info.samplerate);
  }
  std::vector<int16_t> inter(size_t(info.frames) * size_t(info.channels));
  const sf_count_t got = sf_readf_short(f, inter.data(), info.frames);
  sf_close(f);
  Audio a;
  a.rate = info.samplerate;
  a.samples.resize(size_t(std::max<sf_count_t>(got, 0)));
  for (size_t i = 0; i < a.samples.size(); ++i) {
    int sum = 0;
    for (int c = 0; c < info.channels; ++c) sum += inter[i * size_t(info.channels) + size_t(c)];
    a.samples[i] = static_cast<int16_t>(sum / info.channels);
  }
  return a;
}

void write_wav(const std::string& path, const Audio& audio) {
  SF_INFO info{};
  info.samplerate = audio.rate;
  info.channels = 1;
  info.format = SF_FORMAT_WAV | SF_FORMAT_PCM_16;
  SNDFILE* f = sf_open(path.c_str(), SFM_WRITE, &info);
  if (!f) fail("%s: cannot write: %s", path.c_str(), sf_strerror(nullptr));
  const sf_count_t n = sf_write_short(f, audio.samples.data(), sf_count_t(audio.samples.size()));
  sf_close(f);
  if (n != sf_count_t(audio.samples.size())) fail("%s: short write", path.c_str());
}

Audio resample(const Audio& in, int rate) {
  if (in.rate == rate || in.samples.empty()) {
    Audio out = in;
    out.rate = rate;
    return out;
  }
  // Windowed sinc (Blackman, 16 zero crossings each side) with the cut-off at the lower Nyquist.
  // The kernel is tabulated at 1/kSteps of an input sample and interpolated linearly, so an hour
  // of speech converts in seconds.
  constexpr int kZeros = 16, kSteps = 256;
  const double ratio = double(rate) / in.rate;
  const double cutoff = std::min(1.0, ratio);  // relative to the input Nyquist
  const double half_width = kZeros / cutoff;   // in input samples
  const int table_half = int(std::ceil(half_width * kSteps));
  std::vector<float> kernel(size_t(2 * table_half + 2));
  for (int k = 0; k < int(kernel.size()); ++k) {
    const double d = double(k - table_half) / kSteps;  // input samples from the centre
    const double u = std::clamp(d / half_width, -1.0, 1.0);
    const double x = d * cutoff;
    const double sinc =
        std::abs(x) < 1e-9 ? 1.0 : std::sin(std::numbers::pi * x) / (std::numbers::pi * x);
    kernel[size_t(k)] = float(sinc * (0.42 + 0.5 * std::cos(std::numbers::pi * u) +
                                      0.08 * std::cos(2 * std::numbers::pi * u)));
  }
  Audio out;
  out.rate = rate;
  out.samples.resize(size_t(std::floor(double(in.samples.size()) * ratio)));
  const auto n_in = static_cast<long>(in.samples.size());
  for (size_t j = 0; j < out.samples.size(); ++j) {
    const double x = double(j) / ratio;  // position in input samples
    const long lo = std::max(0L, long(std::ceil(x - half_width)));
    const long hi = std::min(n_in - 1, long(std::floor(x + half_width)));
    double acc = 0, wsum = 0;
    for (long i = lo; i <= hi; ++i) {
      const double pos = (double(i) - x) * kSteps + table_half;
      const auto k = size_t(pos);
      const double f = pos - double(k);
      const double w = kernel[k] + f * (kernel[k + 1] - kernel[k]);
      acc += in.samples[size_t(i)] * w;
      wsum += w;
    }
    out.samples[j] = clip16(wsum != 0 ? acc / wsum : 0);
  }
  return out;
}

double rms_dbfs(std::span<const int16_t> s) {
  if (s.empty()) return -std::numeric_limits<double>::infinity();
  double sum = 0;
  for (int16_t v : s) sum += double(v) * v;
  const double rms = std::sqrt(sum / double(s.size())) / 32768.0;
  return rms > 0 ? 20 * std::log10(rms) : -std::numeric_limits<double>::infinity();
}

namespace {

// Adds `noise` (one value per sample) scaled to `snr_db` below the speech level of `audio`.
void mix_at_snr(Audio& audio, const std::vector<double>& noise, double snr_db) {
  // Pauses between words would make the SNR look better than what the recogniser hears, so the
  // signal level counts only the 20 ms blocks within 30 dB of the loudest.
  const size_t block = size_t(std::max(1, audio.rate / 50));
  std::vector<double> powers;
  for (size_t i = 0; i + block <= audio.samples.size(); i += block) {
    double p = 0;
    for (size_t k = i; k < i + block; ++k) p += double(audio.samples[k]) * audio.samples[k];
    powers.push_back(p / double(block));
  }
  const double peak = powers.empty() ? 0 : *std::max_element(powers.begin(), powers.end());
  double sum = 0;
  int n = 0;
  for (double p : powers)
    if (p > peak * 1e-3) sum += p, ++n;
  const double signal = n ? sum / n : 100.0;  // silence: a faint floor (~-50 dBFS)
  double noise_power = 0;
  for (double v : noise) noise_power += v * v;
  noise_power = noise.empty() ? 1 : noise_power / double(noise.size());
  const double scale =
      std::sqrt(signal / std::pow(10.0, snr_db / 10) / std::max(noise_power, 1e-12));
  for (size_t i = 0; i < noise.size(); ++i)
    audio.samples[i] = clip16(audio.samples[i] + scale * noise[i]);
}

}  // namespace

void add_noise(Audio& audio, double snr_db, uint64_t seed, NoiseColor color) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::vector<double> noise(audio.samples.size());
  double b0 = 0, b1 = 0, b2 = 0;  // Kellet's three-pole pink filter (within 0.5 dB of 1/f)
  for (double& v : noise) {
    const double w = gauss(rng);
    if (color == NoiseColor::white) {
      v = w;
    } else {
      b0 = 0.99765 * b0 + w * 0.0990460;
      b1 = 0.96300 * b1 + w * 0.2965164;
      b2 = 0.57000 * b2 + w * 1.0526913;
      v = b0 + b1 + b2 + w * 0.1848;
    }
  }
  if (color == NoiseColor::fan) {
    // A fan: the pink rush, darkened further (one pole at ~300 Hz), and the hum of its motor at
    // the mains frequency of the seed (50 or 60 Hz) with its first harmonics, at a random phase.
    const double mains = rng() % 2 ? 50.0 : 60.0;
    const double pole = std::exp(-2 * std::numbers::pi * 300.0 / audio.rate);
    std::uniform_real_distribution<double> phase(0, 2 * std::numbers::pi);
    const double p1 = phase(rng), p2 = phase(rng), p3 = phase(rng);
    double lp = 0;
    for (size_t i = 0; i < noise.size(); ++i) {
      lp = pole * lp + (1 - pole) * noise[i];
      const double t = 2 * std::numbers::pi * mains * double(i) / audio.rate;
      noise[i] = 4 * lp + 0.5 * std::sin(t + p1) + 0.35 * std::sin(2 * t + p2) +
                 0.2 * std::sin(3 * t + p3);
    }
  }
  mix_at_snr(audio, noise, snr_db);
}

void add_babble(Audio& audio, double snr_db, uint64_t seed, std::span<const Audio> talkers,
                int voices) {
  if (talkers.empty()) fail("add_babble: no talkers");
  std::mt19937_64 rng(seed);
  std::vector<double> noise(audio.samples.size(), 0.0);
  for (int k = 0; k < voices; ++k) {
    // Each voice a talker from a random point, looped: overlapping speech with no gaps.
    const Audio& t = talkers[rng() % talkers.size()];
    if (t.samples.empty()) continue;
    size_t at = rng() % t.samples.size();
    for (double& v : noise) {
      v += t.samples[at];
      if (++at == t.samples.size()) at = 0;
    }
  }
  mix_at_snr(audio, noise, snr_db);
}

}  // namespace hida::voice
