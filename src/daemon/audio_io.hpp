#pragma once

#include <cstdio>
#include <memory>
#include <string>

#include "hida/voice/voice.hpp"

namespace hida::daemon {

// Where hidad's speech goes: the headset (with none, the log only), or in replay `dir`/speech.wav
// with every sentence in `dir`/transcript.txt. Throws hida::Error when `dir` cannot be written.
struct SpeechOutput {
  std::unique_ptr<voice::AudioSink> sink;
  std::FILE* transcript = nullptr;  // replay only; the caller closes it
};
SpeechOutput open_speech_output(const std::string& dir, const std::string& playback_device);

// What the listener reads: the microphone, or `file` (not empty) paced like one.
voice::Listener::Opener audio_input(const std::string& file, const std::string& capture_device);

}  // namespace hida::daemon
