// `hida listen FILE.wav|FILE.raw`: runs the recogniser over a recording and prints one line per
// event, "<seconds> wake <score>" or "<seconds> command <words> <score>" (and
// "<seconds> nomatch" when the wake was followed by nothing the grammar knows), so scripts can
// count them.
#include <CLI/CLI.hpp>
#include <cstdio>

#include "hida/core/cli.hpp"
#include "hida/config/config.hpp"
#include "hida/core/error.hpp"
#include "hida/core/files.hpp"
#include "hida/voice/voice.hpp"

namespace {

int run(int argc, char** argv) {
  CLI::App app{"Print the wake words and commands heard in a recording"};
  std::string file, config_path, grammar_path;
  bool commands_only = false;
  std::string phrase;
  double threshold = 0, check = 0;
  app.add_option("file", file, "16 kHz mono .raw, or any WAV")->required();
  app.add_option("--config", config_path, "hida.yaml to take voice.* from");
  app.add_option("--grammar", grammar_path, "JSGF file instead of HIDA's command grammar");
  app.add_flag("--commands", commands_only, "no wake word: every utterance is a command");
  auto* phrase_option =
      app.add_option("--wake-phrase", phrase, "keyword to spot (default: voice.wake_phrase)");
  auto* threshold_option = app.add_option(
      "--threshold", threshold, "keyword spotting threshold (default: voice.wake_threshold)");
  auto* check_option = app.add_option(
      "--check", check, "wake check threshold (log-likelihood ratio per frame; -100 = none)");
  HIDA_CLI_PARSE(app, argc, argv);

  hida::voice::Settings voice =
      config_path.empty() ? hida::voice::Settings{} : hida::load_config(config_path).voice;
  if (phrase_option->count()) voice.wake_phrase = phrase;
  if (threshold_option->count()) voice.wake_threshold = threshold;
  if (check_option->count()) voice.wake_check = check;
  hida::voice::RecognizerOptions rc = hida::voice::RecognizerOptions::from(voice);
  if (!grammar_path.empty()) rc.grammar = hida::read_text_file(grammar_path);

  const hida::voice::Audio audio =
      hida::voice::resample(hida::voice::read_audio(file), hida::voice::kCaptureRate);
  hida::voice::Recognizer rec(rc);
  using Mode = hida::voice::Recognizer::Mode;
  if (commands_only) rec.set_mode(Mode::command);
  auto print = [&](const std::vector<hida::voice::Recognition>& events) {
    for (const auto& r : events) {
      using K = hida::voice::Recognition::Kind;
      if (r.kind == K::wake) std::printf("%.2f wake %.1f\n", r.time_s, r.score);
      if (r.kind == K::command)
        std::printf("%.2f command %s %.1f margin %.1f\n", r.time_s, r.words.c_str(), r.score,
                    r.margin);
      if (r.kind == K::no_command) std::printf("%.2f nomatch\n", r.time_s);
      if (commands_only) rec.set_mode(Mode::command);
    }
  };
  // 20 ms chunks, as the live listener feeds it.
  const size_t chunk = hida::voice::kCaptureRate / 50;
  for (size_t i = 0; i < audio.samples.size(); i += chunk)
    print(rec.feed({audio.samples.data() + i, std::min(chunk, audio.samples.size() - i)}));
  print(rec.finish());
  return 0;
}

}  // namespace

extern const hida::cli::Command hida_command_listen;
const hida::cli::Command hida_command_listen = {
    "listen", "print wake words and commands heard in a recording", &run};
