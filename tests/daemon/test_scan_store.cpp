#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "hida/core/error.hpp"
#include "hida/daemon/daemon.hpp"

namespace fs = std::filesystem;
using hida::daemon::ScanStore;

static std::string fresh_dir(const std::string& name) {
  const std::string d = std::string(HIDA_TEST_TMP) + "/" + name;
  fs::remove_all(d);
  return d;
}

static void write_bytes(const std::string& dir, size_t n) {
  std::ofstream(dir + "/cloud.ply") << std::string(n, 'x');
}

TEST(ScanStore, SavesNumberedScansAndPrunesTheOldest) {
  ScanStore store(fresh_dir("prune"), 3, 1 << 20);
  for (int i = 0; i < 5; ++i) store.save([](const std::string& d) { write_bytes(d, 100); });
  const auto scans = store.list();
  ASSERT_EQ(scans.size(), 3u);
  EXPECT_EQ(scans.front().id, 3);
  EXPECT_EQ(scans.back().id, 5);
  EXPECT_EQ(scans.back().bytes, 100u);
  EXPECT_TRUE(store.find(4));
  EXPECT_FALSE(store.find(1));
}

TEST(ScanStore, SizeBoundKeepsTheNewestScanAnyway) {
  ScanStore store(fresh_dir("size"), 100, 250);
  for (int i = 0; i < 3; ++i) store.save([](const std::string& d) { write_bytes(d, 100); });
  EXPECT_EQ(store.list().size(), 2u);
  store.save([](const std::string& d) { write_bytes(d, 1000); });  // alone over the bound
  ASSERT_EQ(store.list().size(), 1u);
  EXPECT_EQ(store.list()[0].id, 4);
}

TEST(ScanStore, AFailedSaveLosesNothingAlreadySaved) {
  ScanStore store(fresh_dir("fail"), 3, 1 << 20);
  store.save([](const std::string& d) { write_bytes(d, 10); });
  store.save([](const std::string& d) { write_bytes(d, 10); });
  store.save([](const std::string& d) { write_bytes(d, 10); });
  // A disk that fills up half-way through the fourth scan: count bound must not evict a scan.
  EXPECT_THROW(store.save([](const std::string& d) {
                 write_bytes(d, 10);
                 hida::fail("No space left on device");
               }),
               hida::Error);
  const auto scans = store.list();
  ASSERT_EQ(scans.size(), 3u);
  EXPECT_EQ(scans.front().id, 1);
  for (const auto& e : fs::directory_iterator(store.root()))
    EXPECT_NE(e.path().filename().string().rfind(".tmp-", 0), 0u) << e.path();
}

TEST(ScanStore, LeftoversOfAnInterruptedSaveAreRemovedAtStart) {
  const std::string root = fresh_dir("stale");
  fs::create_directories(root + "/.tmp-7");
  fs::create_directories(root + "/2");
  write_bytes(root + "/.tmp-7", 5);
  ScanStore store(root, 3, 1 << 20);
  EXPECT_FALSE(fs::exists(root + "/.tmp-7"));
  ASSERT_EQ(store.list().size(), 1u);
  EXPECT_EQ(store.save([](const std::string& d) { write_bytes(d, 1); }).id, 3);
}
