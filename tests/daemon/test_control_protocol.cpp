// What hidad's control protocol answers from its scan archive: `scans` as text, `scans json` as
// one JSON array describing the same scans.
#include <gtest/gtest.h>

#include <chrono>
#include <ctime>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "daemon/control_protocol.hpp"
#include "hida/core/error.hpp"

namespace fs = std::filesystem;
using namespace hida;

namespace {

daemon::Settings store_in(const std::string& name) {
  daemon::Settings s;
  s.state_dir = std::string(HIDA_TEST_TMP) + "/" + name;
  fs::remove_all(s.state_dir);
  return s;
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&t, &utc);
  char text[32];
  std::strftime(text, sizeof text, "%FT%TZ", &utc);
  return text;
}

}  // namespace

TEST(ControlProtocol, ScansJsonListsWhatTheTextListsWithTimeAndFiles) {
  daemon::ScanArchive archive(store_in("scans-json"), [](const std::string&) {});
  daemon::ControlHandlers handlers;
  handlers.archive = &archive;
  EXPECT_EQ(daemon::control_reply("scans", handlers), "no saved scans\n");
  EXPECT_EQ(daemon::control_reply("scans json", handlers), "[]\n");

  daemon::MapJob job;
  job.map.xyz = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  job.trajectory.resize(2);
  const std::string before = utc_now();
  archive.save_unprocessed(job, "a test");
  archive.save_unprocessed(job, "a test");
  const std::string after = utc_now();

  const std::string text = daemon::control_reply("scans", handlers);
  const std::string reply = daemon::control_reply("scans json", handlers);
  ASSERT_EQ(reply.back(), '\n');
  EXPECT_EQ(reply.find('\n'), reply.size() - 1) << "one line: " << reply;
  const auto scans = nlohmann::json::parse(reply);
  ASSERT_TRUE(scans.is_array());
  ASSERT_EQ(scans.size(), 2u) << reply;
  std::string expected_text;
  for (int k = 0; k < 2; ++k) {
    const auto& s = scans[size_t(k)];
    EXPECT_EQ(s["id"], k + 1);
    expected_text +=
        strprintf("%d %s %llu\n", s["id"].get<int>(), s["path"].get<std::string>().c_str(),
                  (unsigned long long)s["bytes"].get<uint64_t>());
    EXPECT_EQ(s["files"], nlohmann::json({"cloud.ply", "summary.json", "trajectory.txt"}));
    EXPECT_EQ(s["segmented"], false);
    const std::string saved = s["saved_utc"];
    EXPECT_TRUE(before <= saved && saved <= after) << before << " " << saved << " " << after;
  }
  EXPECT_EQ(expected_text, text);  // the same ids, paths and sizes as the text verb
}
