#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <sys/wait.h>

// Runs the built `hida` binary and returns (exit code, stderr+stdout).
static std::pair<int, std::string> run(const std::string& args) {
  const std::string cmd = std::string(HIDA_EXE) + " " + args + " 2>&1";
  std::FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  char buf[512];
  while (std::fgets(buf, sizeof buf, p)) out += buf;
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

TEST(Cli, UnknownCommandIsAnErrorWithUsage) {
  auto [code, out] = run("frobnicate");
  EXPECT_EQ(code, 2);
  EXPECT_NE(out.find("unknown command 'frobnicate'"), std::string::npos);
  EXPECT_NE(out.find("usage: hida"), std::string::npos);
}

TEST(Cli, HelpListsCommands) {
  auto [code, out] = run("--help");
  EXPECT_EQ(code, 0);
  EXPECT_NE(out.find("commands:"), std::string::npos);
}
