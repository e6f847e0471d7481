// Noise suppression in front of the recogniser: speexdsp's preprocessor, denoising only. The
// acoustic model was trained on quiet speech; a headset in a room hears noise (fans, traffic,
// other people, its own hiss) that pocketsphinx's own -remove_noise only partly removes.
//
// It replaced a hand-written short-time Wiener filter (minimum-statistics noise estimate) on
// `hida bench voice --split tune --variants 12 --commands-only` (900 commands in white noise,
// babble and a fan at 10 dB; the figures are in the commit that made the change): commands heard
// 54.1 % with the Wiener filter, 56.2 % with speexdsp at -15 dB; speexdsp's automatic gain
// control lowered it to 51.4 % and is left off, as is its voice-activity detector (pocketsphinx
// endpoints with its own).
#include <speex/speex_preprocess.h>

#include <cstdlib>

#include "hida/core/error.hpp"
#include "hida/voice/voice.hpp"

namespace hida::voice {
namespace {

// 20 ms at 16 kHz. speexdsp processes whole frames in place, and each frame it returns is the
// one before (measured: a chirp comes out exactly one frame late, for 160, 256 and 320).
constexpr size_t kFrame = 320;

}  // namespace

NoiseSuppressor::NoiseSuppressor(int max_attenuation_db)
    : state_(speex_preprocess_state_init(int(kFrame), kCaptureRate)) {
  if (!state_) fail("speexdsp: cannot make a preprocessor");
  int on = 1, off = 0, level = -std::abs(max_attenuation_db);
  speex_preprocess_ctl(state_, SPEEX_PREPROCESS_SET_DENOISE, &on);
  speex_preprocess_ctl(state_, SPEEX_PREPROCESS_SET_AGC, &off);
  speex_preprocess_ctl(state_, SPEEX_PREPROCESS_SET_NOISE_SUPPRESS, &level);
}

NoiseSuppressor::~NoiseSuppressor() { speex_preprocess_state_destroy(state_); }

size_t NoiseSuppressor::delay_samples() { return kFrame; }

void NoiseSuppressor::process(std::span<const int16_t> in, std::vector<int16_t>& out) {
  out.clear();
  pending_.insert(pending_.end(), in.begin(), in.end());
  size_t at = 0;
  for (; at + kFrame <= pending_.size(); at += kFrame) {
    speex_preprocess_run(state_, pending_.data() + at);
    // The first frame out is the silence before the stream began: dropped, so that output
    // sample i is input sample i.
    if (frames_++ > 0)
      out.insert(out.end(), pending_.begin() + long(at), pending_.begin() + long(at + kFrame));
  }
  pending_.erase(pending_.begin(), pending_.begin() + long(at));
}

}  // namespace hida::voice
