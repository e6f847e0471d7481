// The voice section of config/hida.yaml and the parts built from it.
#include "hida/voice/voice.hpp"

namespace hida::voice {

settings::Section settings_section(Settings& s) {
  using namespace settings;
  return {"voice",
          {{"wake_phrase", s.wake_phrase, Choices{}},
           {"wake_threshold", s.wake_threshold, RealRange{1e-60, 1}},
           {"wake_check", s.wake_check, RealRange{-100, 0}},
           {"capture_device", s.capture_device, Choices{}},
           {"playback_device", s.playback_device, Choices{}},
           {"button_device", s.button_device, Choices{}},
           {"volume", s.volume, RealRange{0, 2}},
           {"speech_rate_wpm", s.speech_rate_wpm, IntRange{80, 450}},
           {"listen_timeout_s", s.listen_timeout_s, RealRange{0.5, 60}},
           {"scan_duration_s", s.scan_duration_s, RealRange{2, 120}},
           {"confirm_margin", s.confirm_margin, RealRange{-1000, 1000}}}};
}

RecognizerOptions RecognizerOptions::from(const Settings& s) {
  RecognizerOptions rc;
  rc.wake_phrase = s.wake_phrase;
  rc.wake_threshold = s.wake_threshold;
  if (s.wake_check > -100) rc.wake_check = s.wake_check;
  rc.command_timeout_s = s.listen_timeout_s;
  return rc;
}

DialogueOptions DialogueOptions::from(const Settings& s) {
  DialogueOptions dc;
  dc.listen_timeout_s = s.listen_timeout_s;
  dc.scan_max_s = s.scan_duration_s;
  dc.wake_phrase = s.wake_phrase;
  dc.confirm_margin = s.confirm_margin;
  return dc;
}

}  // namespace hida::voice
