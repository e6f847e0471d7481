// Echo cancellation in front of the recogniser: speexdsp's MDF adaptive filter, fed HIDA's own
// speech as the reference. It is what lets "stop" and "cancel" through while HIDA talks into a
// bone-conduction headset whose sound reaches the microphone.
#include <speex/speex_echo.h>

#include "hida/core/error.hpp"
#include "hida/voice/voice.hpp"

namespace hida::voice {
namespace {
constexpr size_t kEchoFrame = 160;  // 10 ms at 16 kHz, speexdsp's recommended frame
}

EchoCanceller::EchoCanceller(int tail_ms)
    : state_(speex_echo_state_init(int(kEchoFrame), kCaptureRate * tail_ms / 1000)) {
  if (!state_) fail("speexdsp: cannot make an echo canceller");
  int rate = kCaptureRate;
  speex_echo_ctl(state_, SPEEX_ECHO_SET_SAMPLING_RATE, &rate);
}

EchoCanceller::~EchoCanceller() { speex_echo_state_destroy(state_); }

void EchoCanceller::process(std::span<const int16_t> mic, std::span<const int16_t> played,
                            std::vector<int16_t>& out) {
  if (mic.size() != played.size())
    fail("echo canceller: %zu microphone samples against %zu played", mic.size(), played.size());
  out.clear();
  mic_.insert(mic_.end(), mic.begin(), mic.end());
  played_.insert(played_.end(), played.begin(), played.end());
  size_t at = 0;
  for (; at + kEchoFrame <= mic_.size(); at += kEchoFrame) {
    const size_t n = out.size();
    out.resize(n + kEchoFrame);
    speex_echo_cancellation(state_, mic_.data() + at, played_.data() + at, out.data() + n);
  }
  mic_.erase(mic_.begin(), mic_.begin() + long(at));
  played_.erase(played_.begin(), played_.begin() + long(at));
}

}  // namespace hida::voice
