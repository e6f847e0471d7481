// `hida say TEXT`: speaks through HIDA's speech path (espeak-ng, resampled, volume) on an ALSA
// device or into a WAV file; `--earcon NAME` plays an earcon instead. For checking a headset.
#include <CLI/CLI.hpp>
#include <cstdio>

#include "hida/core/cli.hpp"
#include "hida/core/error.hpp"
#include "hida/voice/voice.hpp"

namespace {

int run(int argc, char** argv) {
  CLI::App app{"Speak a sentence (or play an earcon) on the headset or into a WAV file"};
  std::string text, out, device, earcon;
  const hida::voice::Settings defaults;
  hida::voice::SpeechStyle style;
  style.rate_wpm = defaults.speech_rate_wpm;
  double volume = defaults.volume;
  app.add_option("text", text, "what to say");
  app.add_option("--out", out, "write a WAV file instead of playing");
  app.add_option("--device", device, "ALSA playback device")->default_val(defaults.playback_device);
  app.add_option("--voice", style.voice,
                 "espeak-ng voice (en-us, en-us+f2, ...), flite:NAME or festival:NAME")
      ->capture_default_str();
  app.add_option("--rate", style.rate_wpm, "words per minute")->capture_default_str();
  app.add_option("--volume", volume, "gain")->capture_default_str();
  app.add_option("--earcon", earcon, "listening | scan_start | scan_done | error");
  HIDA_CLI_PARSE(app, argc, argv);
  if (text.empty() == earcon.empty()) hida::fail("give either a text or --earcon");
  hida::voice::check_voice(
      style.voice);  // here, not in the speaker thread, so the exit code says it

  std::unique_ptr<hida::voice::AudioSink> sink;
  if (!out.empty())
    sink = std::make_unique<hida::voice::WavFileSink>(out, hida::voice::kCaptureRate);
  else sink = hida::voice::open_alsa_playback(device);
  hida::voice::Speaker speaker(std::move(sink), style, volume);
  if (!earcon.empty()) {
    bool found = false;
    for (auto e : hida::voice::kEarcons)
      if (earcon == hida::voice::earcon_name(e)) speaker.play(e), found = true;
    if (!found) hida::fail("--earcon: unknown earcon '%s'", earcon.c_str());
  } else {
    speaker.say(text);
  }
  if (!speaker.wait_idle(std::chrono::seconds(60)))
    hida::fail("playback did not finish within 60 s");
  return 0;
}

}  // namespace

extern const hida::cli::Command hida_command_say;
const hida::cli::Command hida_command_say = {"say", "speak a sentence or an earcon (headset check)",
                                             &run};
