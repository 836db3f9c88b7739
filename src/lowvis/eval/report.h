// Report helpers: Markdown tables, number formatting and JSON summaries.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "lowvis/eval/line_metrics.h"

namespace lowvis {

// A GitHub-flavoured Markdown table with padded, aligned columns. A column is
// right-aligned when every non-empty body cell is a number (optionally ending
// in '%'), left-aligned otherwise, unless SetAlignment overrides it. '|' in a
// cell is escaped as "\|".
class MarkdownTable {
 public:
  // Column alignment.
  enum class Align { kAuto, kLeft, kRight, kCenter };

  // A table with these column titles (at least one).
  explicit MarkdownTable(std::vector<std::string> header);

  // Appends a row; throws std::invalid_argument unless it has one cell per column.
  void AddRow(std::vector<std::string> row);

  // Sets the alignment of column `column` (0-based).
  void SetAlignment(int column, Align align);

  // Number of body rows.
  int rows() const { return static_cast<int>(rows_.size()); }

  // The table as Markdown, one line per row, each ending in '\n'.
  std::string ToString() const;

 private:
  std::vector<std::string> header_;
  std::vector<std::vector<std::string>> rows_;
  std::vector<Align> align_;
};

// `v` in fixed notation with `decimals` digits (0..17) after the point;
// "nan", "inf" or "-inf" for non-finite values; never "-0.00".
std::string FormatDouble(double v, int decimals);

// The scores as a JSON object with one member per field.
nlohmann::json ToJson(const LineDetectionScores& scores);

// The scores as a JSON object: epsilons, per-epsilon arrays and visible counts.
nlohmann::json ToJson(const RepeatabilityScores& scores);

}  // namespace lowvis
