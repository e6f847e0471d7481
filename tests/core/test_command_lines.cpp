// What every HIDA tool's command line promises: --version, exit code 2 for a usage error, and a
// usage line that names the tool.
#include <gtest/gtest.h>

#include <string>

#include "hida/core/cli.hpp"
#include "run_command.hpp"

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
      {std::string(HIDA_EXE) + " segment", "hida segment"},
      {std::string(HIDA_EXE) + " bench track --no-such-option", "hida bench track"},
      {std::string(HIDAD_EXE) + " --no-such-option", "hidad"},
      {std::string(HIDACTL_EXE) + " --no-such-option", "hidactl"},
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
