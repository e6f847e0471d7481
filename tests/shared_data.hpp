// Tests on the real data nobody here made: ../shared/data (HIDA_SHARED_DIR, README "Data"). It
// is not part of the repository, so a clone without it skips those tests, naming the folder;
// CI (CI=true) has it, and there a missing folder fails the test instead.
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

namespace hida::test {

inline std::string shared_data(const std::string& relative) {
  return std::string(HIDA_SHARED_DIR) + "/data/" + relative;
}

inline bool in_ci() {
  const char* ci = std::getenv("CI");
  return ci && std::string(ci) == "true";
}

}  // namespace hida::test

#define HIDA_REQUIRE_SHARED_DATA(relative)                                                     \
  if (!std::filesystem::exists(::hida::test::shared_data(relative))) {                         \
    if (::hida::test::in_ci()) FAIL() << ::hida::test::shared_data(relative) << " is missing"; \
    GTEST_SKIP() << "needs the shared data folder " << ::hida::test::shared_data(relative);    \
  }
