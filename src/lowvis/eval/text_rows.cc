#include "lowvis/eval/text_rows.h"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "lowvis/core/error.h"

namespace lowvis::internal {

void ThrowAtLine(const std::string& path, int line_number, const std::string& what) {
  throw IoError(path, "line " + std::to_string(line_number) + ": " + what);
}

std::vector<NumericRow> ReadNumericRows(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError(path, "cannot open file (missing or unreadable)");
  std::vector<NumericRow> rows;
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    const size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream tokens(line);
    NumericRow row;
    row.line_number = line_number;
    std::string token;
    while (tokens >> token) {
      char* end = nullptr;
      const double value = std::strtod(token.c_str(), &end);
      if (end == token.c_str() || *end != '\0') {
        ThrowAtLine(path, line_number, "not a number: '" + token + "'");
      }
      if (!std::isfinite(value)) {
        ThrowAtLine(path, line_number, "non-finite number: '" + token + "'");
      }
      row.values.push_back(value);
    }
    if (!row.values.empty()) rows.push_back(std::move(row));
  }
  if (in.bad()) throw IoError(path, "read error");
  return rows;
}

}  // namespace lowvis::internal
