// The shipped unit must pass systemd's own checks: `systemd-analyze verify` (offline, with
// ExecStart pointing at the built hidad) and an exposure score of at most 3.0 from
// `systemd-analyze security --offline=yes`.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>

#include "run_command.hpp"

#include "hida/core/files.hpp"

namespace fs = std::filesystem;

namespace {
// The unit as shipped, with ExecStart at the built binary (verify needs it to exist).
std::string unit_for_test() {
  std::string unit = hida::read_text_file(HIDA_SOURCE_DIR "/systemd/hida.service");
  unit = std::regex_replace(unit, std::regex("/usr/bin/hidad"), HIDAD_EXE);
  fs::create_directories(HIDA_TEST_TMP);
  const std::string path = std::string(HIDA_TEST_TMP) + "/hida.service";
  std::ofstream(path) << unit;
  return path;
}
}  // namespace

TEST(SystemdUnit, VerifiesCleanly) {
  if (run_command("command -v systemd-analyze").code != 0)
    GTEST_SKIP() << "systemd-analyze not installed";
  const auto [code, out] = run_command("systemd-analyze verify " + unit_for_test());
  EXPECT_EQ(code, 0) << out;
  EXPECT_EQ(out.find("hida.service:"), std::string::npos) << out;  // no warnings about the unit
}

TEST(SystemdUnit, ExposureIsAtMostThree) {
  if (run_command("command -v systemd-analyze").code != 0)
    GTEST_SKIP() << "systemd-analyze not installed";
  const auto [code, out] =
      run_command("systemd-analyze security --offline=yes --no-pager " + unit_for_test());
  std::smatch m;
  ASSERT_TRUE(
      std::regex_search(out, m, std::regex("Overall exposure level for hida.service: ([0-9.]+)")))
      << out;
  EXPECT_LE(std::stod(m[1]), 3.0) << out;
}

TEST(SystemdUnit, IsANotifyServiceWithAWatchdogAndItsOwnUser) {
  const std::string unit = hida::read_text_file(HIDA_SOURCE_DIR "/systemd/hida.service");
  for (const char* line :
       {"Type=notify", "WatchdogSec=", "Restart=on-failure", "User=hida", "StateDirectory=hida",
        "ProtectSystem=strict", "NoNewPrivileges=yes", "PrivateTmp=yes", "DevicePolicy=closed"})
    EXPECT_NE(unit.find(line), std::string::npos) << line;
}

TEST(SystemdUnit, GrantsOnlyTheButtonDeviceNoRealtimeAndBoundedMemory) {
  const std::string unit = hida::read_text_file(HIDA_SOURCE_DIR "/systemd/hida.service");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(unit, m, std::regex("SupplementaryGroups=([^\n]*)"))) << unit;
  EXPECT_EQ(m[1].str().find("input"), std::string::npos) << m[1];
  EXPECT_EQ(unit.find("char-input"), std::string::npos);
  EXPECT_NE(unit.find("DeviceAllow=/dev/hida-button r"), std::string::npos);
  EXPECT_NE(unit.find("RestrictRealtime=yes"), std::string::npos);
  EXPECT_TRUE(std::regex_search(unit, std::regex("\nMemoryMax=[0-9]+[MG]\n")));
  // The udev rule that names the button and gives it to the service's group.
  const std::string rule = hida::read_text_file(HIDA_SOURCE_DIR "/systemd/99-hida-button.rules");
  EXPECT_NE(rule.find("SYMLINK+=\"hida-button\""), std::string::npos);
  EXPECT_NE(rule.find("GROUP=\"hida\""), std::string::npos);
}
