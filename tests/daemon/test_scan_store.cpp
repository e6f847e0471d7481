#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "hida/core/error.hpp"
#include "hida/core/files.hpp"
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

TEST(ScanStore, AFolderNamed999999999DoesNotStopSaving) {
  const std::string root = fresh_dir("ids");
  fs::create_directories(root + "/999999999");
  write_bytes(root + "/999999999", 7);
  ScanStore store(root, 10, 1 << 20);
  // The next id would be 1000000000, which no listing shows; every save after it once failed
  // with "Directory not empty".
  const auto a = store.save([](const std::string& d) { write_bytes(d, 1); });
  const auto b = store.save([](const std::string& d) { write_bytes(d, 2); });
  const auto scans = store.list();
  ASSERT_EQ(scans.size(), 3u);
  EXPECT_EQ(scans[0].bytes, 7u);  // the old one, renumbered, still first
  EXPECT_EQ(scans[1].id, a.id);
  EXPECT_EQ(scans[2].id, b.id);
  EXPECT_EQ(scans[2].bytes, 2u);
  EXPECT_LT(b.id, 1000000000);
}

TEST(ScanStore, AFullDiskRemovesTheOldestScansToSaveTheNewOne) {
  ScanStore store(fresh_dir("full"), 10, 1 << 20);
  // A disk of 250 bytes: a write that would pass that fails as a full disk does.
  auto writer = [&store](size_t n) {
    return [&store, n](const std::string& d) {
      uint64_t used = 0;
      for (const auto& s : store.list()) used += s.bytes;
      if (used + n > 250)
        throw hida::StorageFull(d + "/cloud.ply: storage full: No space left on device");
      write_bytes(d, n);
    };
  };
  EXPECT_EQ(store.save(writer(100)).removed_for_space, 0);
  EXPECT_EQ(store.save(writer(100)).removed_for_space, 0);
  const auto third = store.save(writer(100));
  EXPECT_EQ(third.removed_for_space, 1);
  auto scans = store.list();
  ASSERT_EQ(scans.size(), 2u);
  EXPECT_EQ(scans.front().id, 2);
  EXPECT_EQ(scans.back().id, third.id);
  // A scan that does not fit even then is reported as a full disk, and the newest saved scan stays.
  EXPECT_THROW(store.save(writer(1000)), hida::StorageFull);
  scans = store.list();
  ASSERT_EQ(scans.size(), 1u);
  EXPECT_EQ(scans.front().id, third.id);
  for (const auto& e : fs::directory_iterator(store.root()))
    EXPECT_NE(e.path().filename().string().rfind(".tmp-", 0), 0u) << e.path();
}
