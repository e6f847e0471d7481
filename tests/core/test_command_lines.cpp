// What every HIDA tool's command line promises: --version, exit code 2 for a usage error, a
// usage line that names the tool, and with --json one JSON object on stdout that says what the
// text says.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include "hida/core/cli.hpp"
#include "run_command.hpp"

namespace {

// `command`'s stdout alone (its stderr, where progress and logs go, is dropped) and exit code.
CommandResult stdout_of(const std::string& command) {
  return run_command("{ " + command + " 2>/dev/null; }");
}

// The number after `label` in `text` ("ATE 0.0123 m" -> 0.0123), or NaN.
double number_after(const std::string& text, const std::string& label) {
  const size_t at = text.find(label);
  if (at == std::string::npos) return std::nan("");
  return std::strtod(text.c_str() + at + label.size(), nullptr);
}

// A short simulated recording (1 s, 30 frames, tracked without loss) for the --json tests, made
// by the first test process that needs it (ctest runs each test in a process of its own).
const std::string& recording() {
  static const std::string dir = [] {
    const std::string d = HIDA_TEST_TMP "/json-recording";
    if (std::filesystem::exists(d)) return d;
    const std::string partial = d + ".partial-" + std::to_string(::getpid());
    const CommandResult r =
        run_command(std::string(HIDA_EXE) + " sim --seed 4 --duration 1 --out " + partial);
    EXPECT_EQ(r.code, 0) << r.output;
    std::error_code ec;
    std::filesystem::rename(partial, d, ec);  // fails if a test beside this one made it first
    std::filesystem::remove_all(partial, ec);
    return d;
  }();
  return dir;
}

}  // namespace

TEST(CommandLines, EveryToolAnswersVersion) {
  const std::string expected = std::string("hida ") + hida::cli::version();
  for (const std::string& tool :
       {std::string(HIDA_EXE), std::string(HIDA_EXE) + " track", std::string(HIDA_EXE) + " sim",
        std::string(HIDAD_EXE), std::string(HIDACTL_EXE)}) {
    const CommandResult r = run_command(tool + " --version");
    EXPECT_EQ(r.code, 0) << tool << ": " << r.output;
    EXPECT_NE(r.output.find(expected), std::string::npos) << tool << ": " << r.output;
  }
}

TEST(CommandLines, UsageErrorsExitTwoAndNameTheTool) {
  struct Case {
    std::string command, usage;
  };
  const Case cases[] = {
      {std::string(HIDA_EXE) + " track --no-such-option", "hida track"},
      {std::string(HIDA_EXE) + " track --json --no-such-option", "hida track"},
      {std::string(HIDA_EXE) + " replay --json --no-such-option", "hida replay"},
      {std::string(HIDA_EXE) + " segment", "hida segment"},
      {std::string(HIDA_EXE) + " bench track --no-such-option", "hida bench track"},
      {std::string(HIDAD_EXE) + " --no-such-option", "hidad"},
      {std::string(HIDACTL_EXE) + " --no-such-option", "hidactl"},
      {std::string(HIDACTL_EXE) + " --json --no-such-option", "hidactl"},
  };
  for (const Case& c : cases) {
    const CommandResult r = run_command(c.command);
    EXPECT_EQ(r.code, 2) << c.command << ": " << r.output;
    EXPECT_NE(r.output.find("--help"), std::string::npos) << c.command << ": " << r.output;
    const std::string tool = c.command.substr(0, c.command.find(" --no-such-option"));
    const CommandResult help = run_command(tool + " --help");
    EXPECT_EQ(help.code, 0) << tool;
    EXPECT_NE(help.output.find("Usage: " + c.usage), std::string::npos)
        << tool << ": " << help.output;
  }
}

TEST(CommandLines, DevicesListsTheCamerasOrSaysThereIsNone) {
  // This machine may or may not have a camera: either way the answer is a line and exit 0.
  const CommandResult r = run_command(std::string(HIDA_EXE) + " devices");
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(r.output.find("no RealSense camera connected") != std::string::npos ||
              r.output.find("serial") != std::string::npos)
      << r.output;
}

TEST(CommandLines, ReplayJsonIsOneObjectWithTheRecordingsFrames) {
  const CommandResult text = run_command(std::string(HIDA_EXE) + " replay " + recording());
  ASSERT_EQ(text.code, 0) << text.output;
  EXPECT_NE(text.output.find("played:      30 frames"), std::string::npos) << text.output;
  const CommandResult r = stdout_of(std::string(HIDA_EXE) + " replay --json " + recording());
  ASSERT_EQ(r.code, 0) << r.output;
  const auto j = nlohmann::json::parse(r.output);  // throws unless stdout is exactly JSON
  ASSERT_TRUE(j.is_object()) << r.output;
  EXPECT_EQ(j["source"], recording());
  EXPECT_EQ(j["kind"], "tum");
  EXPECT_EQ(j["frames"], 30);
  EXPECT_EQ(j["played_frames"], j["frames"]);
  EXPECT_EQ(j["ring"]["delivered"], 30);
  EXPECT_EQ(j["intrinsics"]["width"], 640);
  EXPECT_NEAR(j["fps"].get<double>(), number_after(text.output, "fps:"), 1e-3);
  EXPECT_NEAR(j["depth_unit_m"].get<double>(), number_after(text.output, "depth unit:"), 1e-9);
  EXPECT_GT(j["valid_depth_percent"].get<double>(), 0);
}

TEST(CommandLines, TrackJsonIsOneObjectWithTheSameAte) {
  const std::string args = " " + recording() +
                           " --out " HIDA_TEST_TMP "/json-track.txt --groundtruth " + recording() +
                           "/groundtruth.txt";
  const CommandResult text = run_command(std::string(HIDA_EXE) + " track" + args);
  ASSERT_EQ(text.code, 0) << text.output;
  const CommandResult r = stdout_of(std::string(HIDA_EXE) + " track --json" + args);
  ASSERT_EQ(r.code, 0) << r.output;
  const auto j = nlohmann::json::parse(r.output);
  ASSERT_TRUE(j.is_object()) << r.output;
  EXPECT_EQ(j["frames"], 30);
  EXPECT_EQ(j["lost_frames"], 0);
  EXPECT_EQ(j["kind"], "tum");
  EXPECT_GT(j["fps"].get<double>(), 0);
  // Tracking is deterministic: the same ATE as the text run's, to the text's 4 decimals.
  EXPECT_NEAR(j["groundtruth"]["ate_m"].get<double>(), number_after(text.output, "ATE "), 5e-5)
      << text.output << r.output;
  EXPECT_EQ(j["groundtruth"]["poses"], number_after(text.output, "groundtruth.txt: "));
  EXPECT_EQ(j["keyframes"], number_after(text.output, "lost, "));
}

// A long command shows its progress on stderr when that is a terminal (here a pseudo-terminal
// from util-linux's script), and nothing of it in a pipe or a log.
TEST(CommandLines, ProgressShowsOnATerminalOnly) {
  const std::string track = std::string(HIDA_EXE) + " track " + recording() +
                            " --out " HIDA_TEST_TMP "/progress-track.txt";
  const CommandResult piped = run_command(track);
  ASSERT_EQ(piped.code, 0) << piped.output;
  EXPECT_EQ(piped.output.find("hida track: "), std::string::npos) << piped.output;
  const CommandResult tty = run_command("script -qec '" + track + "' /dev/null");
  ASSERT_EQ(tty.code, 0) << tty.output;
  EXPECT_NE(tty.output.find("hida track: 1/30 frames"), std::string::npos) << tty.output;
  EXPECT_NE(tty.output.find("\033[K"), std::string::npos) << tty.output;  // drawn in place
}

TEST(CommandLines, HidactlJsonGoesWithScansOnly) {
  const CommandResult r = run_command(std::string(HIDACTL_EXE) + " --json status");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("only goes with scans"), std::string::npos) << r.output;
}
