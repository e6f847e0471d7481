#include "audio_io.hpp"

#include <filesystem>

#include "hida/core/error.hpp"
#include "hida/core/log.hpp"

namespace hida::daemon {

SpeechOutput open_speech_output(const std::string& dir, const std::string& playback_device) {
  SpeechOutput out;
  if (!dir.empty()) {
    std::filesystem::create_directories(dir);
    // Stereo, as the headset is: the beacon's pan is in the file.
    out.sink = std::make_unique<voice::WavFileSink>(dir + "/speech.wav", voice::kCaptureRate, 2);
    out.transcript = std::fopen((dir + "/transcript.txt").c_str(), "w");
    if (!out.transcript) fail("%s: cannot write transcript.txt", dir.c_str());
    return out;
  }
  try {
    out.sink = voice::open_alsa_playback(playback_device);
  } catch (const std::exception& e) {
    // No headset: keep running (hidactl still answers, the log still tells the story).
    log::error("audio out: %s; speech goes to the log only", e.what());
    out.sink = std::make_unique<voice::NullSink>(voice::kCaptureRate);
  }
  return out;
}

voice::Listener::Opener audio_input(const std::string& file, const std::string& capture_device) {
  return [file, capture_device]() -> std::unique_ptr<voice::AudioSource> {
    return file.empty() ? voice::open_alsa_capture(capture_device)
                        : voice::open_file_capture(file, true);
  };
}

}  // namespace hida::daemon
