// Test-only: locating the inputs of a data test (a dataset under LOWVIS_DATA,
// an opencv-doc file). Without its input a test is skipped with a message
// naming the path, unless LOWVIS_REQUIRE_DATA=1 (CI: .ci/run), where a
// missing input fails the test: a suite cannot pass by skipping its data
// tests. The sizes of the datasets are here too: a data test asserts the count
// it loaded, so a dataset with files missing fails instead of evaluating fewer.
#pragma once

#include <gtest/gtest.h>

#include <cstddef>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>
#include <system_error>

#include "lowvis/eval/data.h"

namespace lowvis::testing {

inline bool DataRequired() {
  const char* v = std::getenv("LOWVIS_REQUIRE_DATA");
  return v != nullptr && std::string(v) == "1";
}

// A file or directory at `path` (no exception on a permission error).
inline bool PathExists(const std::string& path) {
  std::error_code ec;
  return std::filesystem::exists(path, ec);
}

// The dataset sizes of ../shared/data/*/README.md.
inline constexpr size_t kYorkUrbanImages = 51;   // yorkurban/P*/P*.jpg (ECCV training split)
inline constexpr size_t kGrafPairs = 5;          // oxford_graf: img1 -> img2..img6
inline constexpr size_t kHPatchesPairs = 10;     // hpatches_samples: v_churchill, v_wormhole 1 -> 2..6
inline constexpr size_t kNordlandPlaces = 1788;  // nordland_64x32: winter/ queries, summer/ references
inline constexpr size_t kCorridorQueries = 111;  // vprbench_corridor: query/, and as many in ref/
inline constexpr size_t kVprBenchGtFiles = 13;   // vprbench_gt/*/ (12) and vprbench_corridor

}  // namespace lowvis::testing

// Fails the current test with LOWVIS_REQUIRE_DATA=1, else skips it: `what`
// (e.g. "dataset") at `path` is missing; `hint` says how to provide it.
#define LOWVIS_MISSING_INPUT_(what, path, hint)                                                          \
  do {                                                                                                   \
    if (::lowvis::testing::DataRequired()) {                                                             \
      FAIL() << "LOWVIS_REQUIRE_DATA=1 and " << (what) << " missing: " << (path) << " (" << hint << ")"; \
    }                                                                                                    \
    GTEST_SKIP() << (what) << " not found: " << (path) << " (" << hint << ")";                           \
  } while (false)

// Declares `const std::string var` = the dataset folder `name`, or skips
// (fails with LOWVIS_REQUIRE_DATA=1) the current test.
#define LOWVIS_DATASET_OR_SKIP(var, name)                                           \
  const std::optional<std::string> var##_found = ::lowvis::FindDataset(name);       \
  if (!var##_found) {                                                               \
    LOWVIS_MISSING_INPUT_("dataset",                                                \
                          ::lowvis::DataRoot() + "/" + (name),                      \
                          "set LOWVIS_DATA to the folder that holds the datasets"); \
  }                                                                                 \
  const std::string var = *var##_found

// Skips (fails with LOWVIS_REQUIRE_DATA=1) the current test unless the file or
// directory `path` exists; `what` and `hint` name it in the message, e.g.
// LOWVIS_PATH_OR_SKIP(xml, "opencv-doc file", "apt install opencv-doc").
#define LOWVIS_PATH_OR_SKIP(path, what, hint)                \
  do {                                                       \
    const std::string lowvis_input_path = (path);            \
    if (!::lowvis::testing::PathExists(lowvis_input_path)) { \
      LOWVIS_MISSING_INPUT_(what, lowvis_input_path, hint);  \
    }                                                        \
  } while (false)
