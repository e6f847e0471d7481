// `hida guide` end to end on a labelled PLY: what it prints, and its errors.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "guidance/synthetic.hpp"
#include "hida/core/cli.hpp"
#include "hida/core/point_cloud.hpp"

extern const hida::cli::Command hida_command_guide;

namespace {

struct GuideRun {
  int code;
  std::string out, err;
};

GuideRun guide(std::vector<std::string> args) {
  args.insert(args.begin(), "guide");
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  testing::internal::CaptureStdout();
  testing::internal::CaptureStderr();
  const int code =
      hida::cli::run_guarded(hida_command_guide, static_cast<int>(argv.size()), argv.data());
  return {code, testing::internal::GetCapturedStdout(), testing::internal::GetCapturedStderr()};
}

std::string scene_file() {
  std::filesystem::create_directories(HIDA_TEST_TMP);
  const std::string path = std::string(HIDA_TEST_TMP) + "/scene.ply";
  hida::PointCloud cloud;
  hida::guidance::synthetic::add_floor(cloud, {-3, -3}, {3, 3}, 0.04);
  hida::guidance::synthetic::Box sofa;
  sofa.center = {0, 2.0};  // to the left of a wearer facing +x
  sofa.half = {0.9, 0.4};
  sofa.nyu40 = 6;
  sofa.instance_id = 1;
  hida::guidance::synthetic::add_box(cloud, sofa, 0.02);
  hida::write_ply(path, cloud);
  return path;
}

TEST(GuideCommand, FindsTheCouchAndPrintsJson) {
  const std::string ply = scene_file();
  const std::string png = std::string(HIDA_TEST_TMP) + "/guide.png";
  const GuideRun r = guide(
      {ply, "--pose", "0,0,0", "--ask", "find the couch", "--verbosity", "brief", "--png", png});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out.rfind("say: Sofa, 1.6 metres, nine o'clock.\n", 0), 0u) << r.out;
  EXPECT_EQ(r.out.find("instance_id"), std::string::npos) << "JSON only with --json:\n" << r.out;
  EXPECT_TRUE(std::filesystem::exists(png));
  const GuideRun json = guide({ply, "--pose", "0,0,0", "--ask", "find the couch", "--json"});
  ASSERT_EQ(json.code, 0) << json.err;
  EXPECT_EQ(json.out.rfind("{", 0), 0u) << json.out;  // nothing but the JSON
  EXPECT_NE(json.out.find("\"instance_id\": 1"), std::string::npos) << json.out;
  // Facing the sofa (yaw 90 degrees) it is ahead, said relatively.
  const GuideRun ahead =
      guide({ply, "--pose", "0,0,90", "--ask", "where is the sofa", "--wording", "relative"});
  ASSERT_EQ(ahead.code, 0) << ahead.err;
  EXPECT_EQ(ahead.out.rfind("say: Sofa, 1.6 metres, ahead.", 0), 0u) << ahead.out;
  const GuideRun obstacles =
      guide({ply, "--pose", "0,0,90", "--ask", "obstacles", "--range", "2", "--json"});
  ASSERT_EQ(obstacles.code, 0) << obstacles.err;
  EXPECT_NE(obstacles.out.find("\"query\": \"obstacles\""), std::string::npos);
}

TEST(GuideCommand, BadInputIsAnErrorNotACrash) {
  const std::string ply = scene_file();
  GuideRun r = guide({ply, "--pose", "0,0", "--ask", "obstacles"});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("--pose"), std::string::npos) << r.err;
  r = guide({ply, "--pose", "0,0,0", "--ask", "sing a song"});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("--ask"), std::string::npos) << r.err;
  r = guide({ply, "--pose", "0,0,0", "--verbosity", "chatty"});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("guidance.verbosity"), std::string::npos) << r.err;
  r = guide({std::string(HIDA_TEST_TMP) + "/missing.ply", "--pose", "0,0,0"});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("missing.ply"), std::string::npos) << r.err;
  // A cloud without labels cannot be guided on.
  const std::string bare = std::string(HIDA_TEST_TMP) + "/bare.ply";
  hida::PointCloud cloud;
  cloud.xyz = {{0, 0, 0}, {1, 0, 0}};
  hida::write_ply(bare, cloud);
  r = guide({bare, "--pose", "0,0,0"});
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("labels"), std::string::npos) << r.err;
}

}  // namespace
