// Internal: reading whitespace-separated numeric text files with '#' comments.
#pragma once

#include <string>
#include <vector>

namespace lowvis::internal {

// One non-comment, non-blank line of a numeric text file.
struct NumericRow {
  int line_number = 0;         // 1-based line number in the file
  std::vector<double> values;  // the finite numbers on that line
};

// Reads `path` into numeric rows. Blank lines are skipped, and '#' starts a
// comment that runs to the end of the line. Throws IoError naming the path if
// the file cannot be opened, and the path and line number if a token is not a
// finite number.
std::vector<NumericRow> ReadNumericRows(const std::string& path);

// Throws IoError "PATH: line N: WHAT".
[[noreturn]] void ThrowAtLine(const std::string& path, int line_number, const std::string& what);

}  // namespace lowvis::internal
