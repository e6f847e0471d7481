// ALSA playback sink (stereo s16, mono where the device has one channel) and capture source
// (mono s16), with xrun recovery (snd_pcm_recover) and
// device-loss handling (a Bluetooth headset walks out of range).
#include <alsa/asoundlib.h>

#include <chrono>
#include <thread>

#include "hida/core/error.hpp"
#include "hida/core/log.hpp"
#include "hida/voice/voice.hpp"

namespace hida::voice {
namespace {

using Clock = std::chrono::steady_clock;

snd_pcm_t* open_pcm(const std::string& device, snd_pcm_stream_t stream, int rate, int mode,
                    int& actual_rate, unsigned channels = 1) {
  snd_pcm_t* pcm = nullptr;
  const char* what = stream == SND_PCM_STREAM_PLAYBACK ? "playback" : "capture";
  if (int err = snd_pcm_open(&pcm, device.c_str(), stream, mode); err < 0)
    fail("ALSA %s device '%s': %s", what, device.c_str(), snd_strerror(err));
  // soft_resample = 1: a plug device converts; 100 ms of buffer rides out scheduling hiccups.
  if (int err = snd_pcm_set_params(pcm, SND_PCM_FORMAT_S16_LE, SND_PCM_ACCESS_RW_INTERLEAVED,
                                   channels, unsigned(rate), 1, 100000);
      err < 0) {
    snd_pcm_close(pcm);
    fail("ALSA %s device '%s': cannot set %u-channel s16 at %d Hz: %s", what, device.c_str(),
         channels, rate, snd_strerror(err));
  }
  snd_pcm_hw_params_t* hw = nullptr;
  snd_pcm_hw_params_alloca(&hw);
  unsigned r = unsigned(rate);
  if (snd_pcm_hw_params_current(pcm, hw) == 0) snd_pcm_hw_params_get_rate(hw, &r, nullptr);
  actual_rate = int(r);
  return pcm;
}

class AlsaPlayback final : public AudioSink {
 public:
  // Stereo for the beacon's pan; a one-channel device gets mono.
  AlsaPlayback(std::string device, int rate) : device_(std::move(device)) {
    try {
      pcm_ = open_pcm(device_, SND_PCM_STREAM_PLAYBACK, rate, 0, rate_, 2);
    } catch (const Error& e) {
      log::notice("%s; playing mono", e.what());
      channels_ = 1;
      pcm_ = open_pcm(device_, SND_PCM_STREAM_PLAYBACK, rate, 0, rate_, 1);
    }
  }
  ~AlsaPlayback() override {
    if (pcm_) snd_pcm_close(pcm_);
  }
  int rate() const override { return rate_; }
  int channels() const override { return int(channels_); }

  void write(std::span<const int16_t> s) override {
    if (!pcm_ && !reopen()) return;  // device gone: speech is lost, not queued forever
    const size_t frames = s.size() / channels_;
    size_t done = 0;
    while (done < frames) {
      snd_pcm_sframes_t n = snd_pcm_writei(pcm_, s.data() + done * channels_, frames - done);
      if (n < 0) n = snd_pcm_recover(pcm_, int(n), 1);  // underrun / suspend
      if (n < 0) {
        log::warn("ALSA playback '%s' lost: %s", device_.c_str(), snd_strerror(int(n)));
        snd_pcm_close(pcm_);
        pcm_ = nullptr;
        lost_at_ = Clock::now();
        return;
      }
      done += size_t(n);
    }
  }
  void drop() override {
    if (!pcm_) return;
    snd_pcm_drop(pcm_);
    snd_pcm_prepare(pcm_);
  }
  void drain() override {
    if (!pcm_) return;
    snd_pcm_drain(pcm_);
    snd_pcm_prepare(pcm_);
  }

 private:
  // At most one reopen attempt a second, so a vanished headset costs no CPU.
  bool reopen() {
    if (Clock::now() - lost_at_ < std::chrono::seconds(1)) return false;
    lost_at_ = Clock::now();
    try {
      int r = 0;
      pcm_ = open_pcm(device_, SND_PCM_STREAM_PLAYBACK, rate_, 0, r, channels_);
      if (r != rate_) {
        snd_pcm_close(pcm_);
        pcm_ = nullptr;
        return false;
      }
      log::notice("ALSA playback '%s' back", device_.c_str());
      return true;
    } catch (const Error&) { return false; }
  }

  std::string device_;
  snd_pcm_t* pcm_ = nullptr;
  int rate_ = 0;
  unsigned channels_ = 2;
  Clock::time_point lost_at_{};
};

class AlsaCapture final : public AudioSource {
 public:
  explicit AlsaCapture(const std::string& device) : device_(device) {
    int r = 0;
    pcm_ = open_pcm(device, SND_PCM_STREAM_CAPTURE, kCaptureRate, SND_PCM_NONBLOCK, r);
    if (r != kCaptureRate) {
      snd_pcm_close(pcm_);
      fail("ALSA capture device '%s' runs at %d Hz, not %d", device.c_str(), r, kCaptureRate);
    }
    snd_pcm_start(pcm_);
    start_ = Clock::now();
  }
  ~AlsaCapture() override { snd_pcm_close(pcm_); }

  Status read(std::span<int16_t> out, size_t& n, std::chrono::milliseconds timeout) override {
    n = 0;
    // Devices without a clock (ALSA's null and file PCMs) deliver faster than real time; pace
    // them so the recogniser's timeouts mean seconds and no thread spins.
    // A clocked device is never ahead; re-basing whenever it lags keeps clock drift from adding up.
    const auto delivered_time = std::chrono::microseconds(delivered_ * 1000000 / kCaptureRate);
    const auto ahead = start_ + delivered_time - Clock::now();
    if (ahead < Clock::duration::zero()) start_ = Clock::now() - delivered_time;
    if (ahead > std::chrono::milliseconds(20)) {
      if (ahead > timeout) {
        std::this_thread::sleep_for(timeout);
        return Status::timeout;
      }
      std::this_thread::sleep_for(ahead);
    }
    int w = snd_pcm_wait(pcm_, int(timeout.count()));
    if (w == 0) return Status::timeout;
    if (w < 0 && snd_pcm_recover(pcm_, w, 1) < 0) return lost(w);
    snd_pcm_sframes_t got = snd_pcm_readi(pcm_, out.data(), out.size());
    if (got == -EAGAIN) return Status::timeout;
    if (got < 0) {
      const int err = int(got);
      if (snd_pcm_recover(pcm_, err, 1) < 0) return lost(err);
      log::info("ALSA capture '%s': recovered from %s", device_.c_str(), snd_strerror(err));
      snd_pcm_start(pcm_);
      return Status::timeout;
    }
    n = size_t(got);
    delivered_ += int64_t(n);
    return Status::ok;
  }
  std::string last_fault() const override { return fault_; }

 private:
  Status lost(int err) {
    fault_ = strprintf("ALSA capture '%s': %s", device_.c_str(), snd_strerror(err));
    return Status::fault;
  }

  std::string device_;
  snd_pcm_t* pcm_ = nullptr;
  Clock::time_point start_;
  int64_t delivered_ = 0;
  std::string fault_;
};

}  // namespace

std::unique_ptr<AudioSink> open_alsa_playback(const std::string& device, int rate) {
  return std::make_unique<AlsaPlayback>(device, rate);
}

std::unique_ptr<AudioSource> open_alsa_capture(const std::string& device) {
  return std::make_unique<AlsaCapture>(device);
}

}  // namespace hida::voice
