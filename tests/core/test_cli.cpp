#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "run_command.hpp"

static CommandResult hida(const std::string& args) {
  return run_command(std::string(HIDA_EXE) + " " + args);
}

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

// `hida ARGS` must fail with exit code 1 and say each of `phrases`.
static void expect_error_saying(const std::string& args,
                                std::initializer_list<const char*> phrases) {
  auto [code, out] = hida(args);
  EXPECT_EQ(code, 1) << out;
  for (const char* p : phrases)
    EXPECT_NE(out.find(p), std::string::npos) << p << " not in: " << out;
}

TEST(Cli, ThreadCountsAreCappedAsTheConfigCapsPerceptionThreads) {
  // Once, 100000 threads were started until the process aborted.
  expect_error_saying("sim --seed 1 --duration 0.1 --threads 100000 --out " HIDA_TEST_TMP
                      "/threads-sim",
                      {"threads must be in [0, 256]", "got 100000"});
  expect_error_saying("net --weights " HIDA_SOURCE_DIR
                      "/models/hida-ddunet-s.safetensors --cloud x.ply --out " HIDA_TEST_TMP
                      "/threads-net.npz --threads 100000",
                      {"threads must be in [0, 256]", "got 100000"});
}

TEST(Cli, ReplayOfAnUnreadableRecordingExitsWithAnError) {
  const std::string dir = HIDA_TEST_TMP "/unreadable-recording";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir + "/depth");
  std::ofstream(dir + "/depth.txt") << "1.0 depth/1.0.png\n2.0 depth/2.0.png\n";
  std::ofstream(dir + "/intrinsics.json")
      << R"({"width": 8, "height": 6, "fx": 5, "fy": 5, "cx": 4, "cy": 3, "depth_unit": 0.001})";
  std::ofstream(dir + "/depth/1.0.png") << "not a png at all";
  std::ofstream(dir + "/depth/2.0.png") << "nor this";
  // Once: "event: recording unreadable (...)" on stderr, and exit code 0.
  expect_error_saying("replay " + dir, {"recording unreadable", "1.0.png"});
}

TEST(Cli, ReplayOfARecordingMissingOneFrameEnds) {
  const std::string dir = HIDA_TEST_TMP "/missing-frame";
  std::filesystem::remove_all(dir);
  auto [made, sim_out] = hida("sim --seed 3 --duration 0.2 --out " + dir);
  ASSERT_EQ(made, 0) << sim_out;
  std::vector<std::filesystem::path> pngs;
  for (const auto& e : std::filesystem::directory_iterator(dir + "/depth"))
    pngs.push_back(e.path());
  ASSERT_GE(pngs.size(), 3u);
  std::sort(pngs.begin(), pngs.end());
  std::filesystem::remove(pngs[1]);
  // Once: a fault, a reopen at frame 0, the same gap, for ever.
  auto [code, out] = run_command("timeout 60 " + std::string(HIDA_EXE) + " replay " + dir);
  EXPECT_EQ(code, 0) << out;
  EXPECT_NE(out.find("played:      " + std::to_string(pngs.size() - 1) + " frames"),
            std::string::npos)
      << out;
}
