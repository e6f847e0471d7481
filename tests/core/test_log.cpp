// What a log line carries into the journal: its fields, and the scan of the thread that wrote it.
#include <gtest/gtest.h>

#include <thread>

#include "hida/core/log.hpp"

using namespace hida;

TEST(Log, JournalFieldsNameThePriorityProgramComponentAndScan) {
  EXPECT_EQ(
      log::journal_fields(log::Level::notice, "scans: saved scan 4 (10 bytes) in /x/4", "hidad", 3),
      (std::vector<std::string>{"MESSAGE=scans: saved scan 4 (10 bytes) in /x/4", "PRIORITY=5",
                                "SYSLOG_IDENTIFIER=hidad", "HIDA_COMPONENT=scans",
                                "HIDA_SCAN_ID=3"}));
  EXPECT_EQ(log::journal_fields(log::Level::warning, "audio in: gone (reconnecting)", "hidad", 0),
            (std::vector<std::string>{"MESSAGE=audio in: gone (reconnecting)", "PRIORITY=4",
                                      "SYSLOG_IDENTIFIER=hidad", "HIDA_COMPONENT=audio in"}));
  // No "part: " prefix (a path, a sentence, a colon far in): no component.
  for (const char* m : {"/tmp/x: cannot open", "Scan done: 3 chairs", "no prefix at all",
                        "a very long leading phrase: then"})
    EXPECT_EQ(log::journal_fields(log::Level::error, m, "hida", 0).size(), 3u) << m;
}

TEST(Log, ScanScopesNestAndRestorePerThread) {
  EXPECT_EQ(log::current_scan(), 0);
  {
    const log::ScanScope outer(7);
    EXPECT_EQ(log::current_scan(), 7);
    {
      const log::ScanScope inner(8);
      EXPECT_EQ(log::current_scan(), 8);
      int other = -1;
      std::thread([&] { other = log::current_scan(); }).join();
      EXPECT_EQ(other, 0);  // another thread has its own, unset
      std::thread([] {
        const log::ScanScope mine(9);
        EXPECT_EQ(log::current_scan(), 9);
      }).join();
      EXPECT_EQ(log::current_scan(), 8);  // untouched by the other thread's scope
    }
    EXPECT_EQ(log::current_scan(), 7);
  }
  EXPECT_EQ(log::current_scan(), 0);
}
