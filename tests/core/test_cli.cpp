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
