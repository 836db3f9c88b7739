// Test-only: locating a dataset in a data test. Without the dataset the test
// is skipped with a message naming the path, unless LOWVIS_REQUIRE_DATA=1
// (CI), where a missing dataset fails the test: a suite cannot pass by
// skipping its data tests.
#pragma once

#include <cstdlib>
#include <optional>
#include <string>

#include <gtest/gtest.h>

#include "lowvis/eval/data.h"

namespace lowvis::testing {

inline bool DataRequired() {
  const char* v = std::getenv("LOWVIS_REQUIRE_DATA");
  return v != nullptr && std::string(v) == "1";
}

}  // namespace lowvis::testing

// Declares `const std::string var` = the dataset folder `name`, or skips
// (fails with LOWVIS_REQUIRE_DATA=1) the current test.
#define LOWVIS_DATASET_OR_SKIP(var, name)                                                \
  const std::optional<std::string> var##_found = ::lowvis::FindDataset(name);            \
  if (!var##_found) {                                                                    \
    if (::lowvis::testing::DataRequired()) {                                             \
      FAIL() << "LOWVIS_REQUIRE_DATA=1 and dataset missing: " << ::lowvis::DataRoot()    \
             << "/" << (name);                                                           \
    }                                                                                    \
    GTEST_SKIP() << "dataset not found: " << ::lowvis::DataRoot() << "/" << (name);      \
  }                                                                                      \
  const std::string var = *var##_found
