#include "lowvis/eval/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <utility>

#include <nlohmann/json.hpp>

#include "lowvis/core/error.h"

namespace lowvis {
namespace {

// Display width: UTF-8 code points.
size_t Width(const std::string& s) {
  size_t n = 0;
  for (unsigned char c : s) {
    if ((c & 0xC0) != 0x80) ++n;
  }
  return n;
}

std::string Escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '|') out += '\\';
    if (c == '\n') {
      out += ' ';
      continue;
    }
    out += c;
  }
  return out;
}

bool IsNumber(const std::string& s) {
  std::string t = s;
  if (!t.empty() && t.back() == '%') t.pop_back();
  if (t.empty()) return false;
  char* end = nullptr;
  std::strtod(t.c_str(), &end);
  return end != t.c_str() && *end == '\0';
}

std::string Pad(const std::string& s, size_t width, MarkdownTable::Align align) {
  const size_t w = Width(s);
  if (w >= width) return s;
  const size_t gap = width - w;
  switch (align) {
    case MarkdownTable::Align::kRight:
      return std::string(gap, ' ') + s;
    case MarkdownTable::Align::kCenter:
      return std::string(gap / 2, ' ') + s + std::string(gap - gap / 2, ' ');
    default:
      return s + std::string(gap, ' ');
  }
}

}  // namespace

MarkdownTable::MarkdownTable(std::vector<std::string> header) : header_(std::move(header)) {
  LOWVIS_CHECK_ARG(!header_.empty(), "header", "at least one column", "none");
  for (std::string& h : header_) h = Escape(h);
  align_.assign(header_.size(), Align::kAuto);
}

void MarkdownTable::AddRow(std::vector<std::string> row) {
  LOWVIS_CHECK_ARG(row.size() == header_.size(), "row",
                   std::to_string(header_.size()) + " cells", row.size());
  for (std::string& cell : row) cell = Escape(cell);
  rows_.push_back(std::move(row));
}

void MarkdownTable::SetAlignment(int column, Align align) {
  LOWVIS_CHECK_ARG(column >= 0 && column < static_cast<int>(header_.size()), "column",
                   "a value in [0, " + std::to_string(header_.size()) + ")", column);
  align_[column] = align;
}

std::string MarkdownTable::ToString() const {
  const size_t cols = header_.size();
  std::vector<size_t> width(cols, 3);
  std::vector<Align> align(align_);
  for (size_t c = 0; c < cols; ++c) {
    width[c] = std::max(width[c], Width(header_[c]));
    bool numeric = false, all_numeric = true;
    for (const auto& row : rows_) {
      width[c] = std::max(width[c], Width(row[c]));
      if (row[c].empty()) continue;
      if (IsNumber(row[c])) {
        numeric = true;
      } else {
        all_numeric = false;
      }
    }
    if (align[c] == Align::kAuto) align[c] = numeric && all_numeric ? Align::kRight : Align::kLeft;
  }
  std::string out;
  auto line = [&](const std::vector<std::string>& cells) {
    out += '|';
    for (size_t c = 0; c < cols; ++c) out += ' ' + Pad(cells[c], width[c], align[c]) + " |";
    out += '\n';
  };
  line(header_);
  out += '|';
  for (size_t c = 0; c < cols; ++c) {
    std::string rule(width[c], '-');
    if (align[c] == Align::kLeft || align[c] == Align::kCenter) rule[0] = ':';
    if (align[c] == Align::kRight || align[c] == Align::kCenter) rule.back() = ':';
    out += ' ' + rule + " |";
  }
  out += '\n';
  for (const auto& row : rows_) line(row);
  return out;
}

std::string FormatDouble(double v, int decimals) {
  LOWVIS_CHECK_ARG(decimals >= 0 && decimals <= 17, "decimals", "a value in [0, 17]", decimals);
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  const int n = std::snprintf(nullptr, 0, "%.*f", decimals, v);
  std::string s(static_cast<size_t>(n) + 1, '\0');
  std::snprintf(s.data(), s.size(), "%.*f", decimals, v);
  s.resize(static_cast<size_t>(n));
  if (s[0] == '-' && s.find_first_not_of("-0.") == std::string::npos) s.erase(0, 1);
  return s;
}

nlohmann::json ToJson(const LineDetectionScores& scores) {
  return nlohmann::json{{"precision", scores.precision},
                        {"recall", scores.recall},
                        {"f_score", scores.f_score},
                        {"iou", scores.iou},
                        {"detected_length", scores.detected_length},
                        {"gt_length", scores.gt_length}};
}

nlohmann::json ToJson(const RepeatabilityScores& scores) {
  return nlohmann::json{{"epsilons", scores.epsilons},
                        {"repeatability_structural", scores.repeatability_structural},
                        {"localization_error_structural", scores.localization_error_structural},
                        {"repeatability_orthogonal", scores.repeatability_orthogonal},
                        {"localization_error_orthogonal", scores.localization_error_orthogonal},
                        {"num_repeated_structural", scores.num_repeated_structural},
                        {"num_repeated_orthogonal", scores.num_repeated_orthogonal},
                        {"repeatability_length", scores.repeatability_length},
                        {"n1_visible", scores.n1_visible},
                        {"n2_visible", scores.n2_visible}};
}

}  // namespace lowvis
