// Noise suppression in front of the recogniser: a short-time Wiener filter with a decision-
// directed a-priori SNR (Ephraim & Malah 1984) and a minimum-statistics noise estimate (Martin
// 2001, simplified: the minimum of the smoothed power over ~1 s, scaled for its bias). The
// acoustic model was trained on quiet speech; a headset in a room hears steady noise (fans,
// traffic, its own hiss) that pocketsphinx's own -remove_noise only partly removes.
#include <algorithm>
#include <cmath>
#include <complex>
#include <numbers>

#include "hida/voice/voice.hpp"

namespace hida::voice {
namespace {

constexpr size_t kFrame = 512;            // 32 ms at 16 kHz
constexpr size_t kHop = kFrame / 2;       // 50 % overlap: sqrt-Hann in and out sums to one
constexpr size_t kBins = kFrame / 2 + 1;
constexpr double kPowerSmoothing = 0.85;  // of |X|^2 before the minimum search
// Minimum search over 6 x 40 frames of 16 ms ~ 3.8 s: a sentence can keep a band busy for a
// second or two, and a shorter window takes that speech for noise.
constexpr int kSubWindowFrames = 40;
constexpr int kSubWindows = 6;
constexpr double kMinimumBias = 1.8;      // the minimum of a smoothed periodogram underestimates
constexpr double kDecisionDirected = 0.98;
constexpr double kMinPrioriSnr = 0.003;   // -25 dB

// In-place iterative radix-2 FFT (n a power of two); inverse without the 1/n.
void fft(std::vector<std::complex<double>>& a, bool inverse) {
  const size_t n = a.size();
  for (size_t i = 1, j = 0; i < n; ++i) {
    size_t bit = n >> 1;
    for (; j & bit; bit >>= 1) j ^= bit;
    j ^= bit;
    if (i < j) std::swap(a[i], a[j]);
  }
  for (size_t len = 2; len <= n; len <<= 1) {
    const double ang = 2 * std::numbers::pi / double(len) * (inverse ? 1 : -1);
    const std::complex<double> wl(std::cos(ang), std::sin(ang));
    for (size_t i = 0; i < n; i += len) {
      std::complex<double> w(1);
      for (size_t k = 0; k < len / 2; ++k, w *= wl) {
        const auto u = a[i + k], v = a[i + k + len / 2] * w;
        a[i + k] = u + v;
        a[i + k + len / 2] = u - v;
      }
    }
  }
}

}  // namespace

NoiseSuppressor::NoiseSuppressor(double gain_floor)
    : gain_floor_(gain_floor),
      window_(kFrame),
      input_(kFrame, 0.0),
      overlap_(kHop, 0.0),
      smoothed_(kBins, 0.0),
      window_min_(kBins, 0.0),
      sub_mins_(size_t(kSubWindows) * kBins, 0.0),
      prev_clean_(kBins, 0.0),
      spectrum_(kFrame) {
  for (size_t i = 0; i < kFrame; ++i)
    window_[i] = std::sqrt(0.5 - 0.5 * std::cos(2 * std::numbers::pi * double(i) / double(kFrame)));
}

size_t NoiseSuppressor::delay_samples() { return kFrame - kHop; }

void NoiseSuppressor::process(std::span<const int16_t> in, std::vector<int16_t>& out) {
  out.clear();
  for (int16_t s : in) {
    input_[filled_++ + (kFrame - kHop)] = s;
    if (filled_ < kHop) continue;
    filled_ = 0;
    process_frame(out);
    std::copy(input_.begin() + kHop, input_.end(), input_.begin());
  }
}

void NoiseSuppressor::process_frame(std::vector<int16_t>& out) {
  for (size_t i = 0; i < kFrame; ++i) spectrum_[i] = input_[i] * window_[i];
  fft(spectrum_, false);

  // Noise power: the minimum of the smoothed power over the last kSubWindows sub-windows.
  const bool first = frames_ == 0;
  for (size_t k = 0; k < kBins; ++k) {
    const double p = std::norm(spectrum_[k]);
    smoothed_[k] = first ? p : kPowerSmoothing * smoothed_[k] + (1 - kPowerSmoothing) * p;
    window_min_[k] = (frames_ % kSubWindowFrames == 0) ? smoothed_[k] : std::min(window_min_[k], smoothed_[k]);
  }
  const size_t slot = size_t(frames_ / kSubWindowFrames) % kSubWindows;
  std::copy(window_min_.begin(), window_min_.end(), sub_mins_.begin() + long(slot * kBins));
  const int windows_seen = int(std::min<int64_t>(kSubWindows, frames_ / kSubWindowFrames + 1));

  for (size_t k = 0; k < kBins; ++k) {
    double noise = window_min_[k];
    for (int w = 0; w < windows_seen; ++w) noise = std::min(noise, sub_mins_[size_t(w) * kBins + k]);
    noise = std::max(kMinimumBias * noise, 1e-3);
    const double power = std::norm(spectrum_[k]);
    const double posterior = power / noise;
    const double prior = std::max(kMinPrioriSnr, kDecisionDirected * prev_clean_[k] / noise +
                                                     (1 - kDecisionDirected) * std::max(posterior - 1, 0.0));
    const double gain = std::max(gain_floor_, prior / (1 + prior));
    prev_clean_[k] = gain * gain * power;
    spectrum_[k] *= gain;
    if (k > 0 && k < kFrame / 2) spectrum_[kFrame - k] = std::conj(spectrum_[k]);
  }
  ++frames_;

  fft(spectrum_, true);
  for (size_t i = 0; i < kHop; ++i) {
    // The first frame's first half is the zeros the stream started with: not audio, and digital
    // silence would mislead the decoder's own noise tracking.
    const double v = overlap_[i] + spectrum_[i].real() * window_[i] / double(kFrame);
    if (frames_ > 1) out.push_back(static_cast<int16_t>(std::clamp(std::lround(v), -32768L, 32767L)));
    overlap_[i] = spectrum_[i + kHop].real() * window_[i + kHop] / double(kFrame);
  }
}

}  // namespace hida::voice
