#include <gtest/gtest.h>

#include <string>

#include "run_command.hpp"

static CommandResult hida(const std::string& args) { return run_command(std::string(HIDA_EXE) + " " + args); }

TEST(Cli, UnknownCommandIsAnErrorWithUsage) {
  auto [code, out] = hida("frobnicate");
  EXPECT_EQ(code, 2);
  EXPECT_NE(out.find("unknown command 'frobnicate'"), std::string::npos);
  EXPECT_NE(out.find("usage: hida"), std::string::npos);
}

TEST(Cli, HelpListsCommands) {
  auto [code, out] = hida("--help");
  EXPECT_EQ(code, 0);
  EXPECT_NE(out.find("commands:"), std::string::npos);
}

TEST(Cli, ThreadCountsAreCappedAsTheConfigCapsPerceptionThreads) {
  // Once, 100000 threads were started until the process aborted.
  auto [code, out] = hida("sim --seed 1 --duration 0.1 --threads 100000 --out " HIDA_TEST_TMP "/threads-sim");
  EXPECT_EQ(code, 1) << out;
  EXPECT_NE(out.find("threads must be in [0, 256]"), std::string::npos) << out;
  EXPECT_NE(out.find("got 100000"), std::string::npos) << out;
}
