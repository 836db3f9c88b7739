#include "lowvis/eval/vpr_metrics.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <numeric>
#include <sstream>

#include "lowvis/core/error.h"
#include "lowvis/eval/text_rows.h"

namespace lowvis {

void CheckPlaceInputs(const SimilarityMatrix& S, const PlaceGroundTruth& gt) {
  LOWVIS_CHECK_ARG(S.queries >= 0 && S.references >= 0, "S", "non-negative dimensions",
                   std::to_string(S.queries) + "x" + std::to_string(S.references));
  LOWVIS_CHECK_ARG(S.values.size() == static_cast<size_t>(S.queries) * S.references, "S.values.size()",
                   std::to_string(static_cast<size_t>(S.queries) * S.references), S.values.size());
  LOWVIS_CHECK_ARG(gt.size() == static_cast<size_t>(S.queries), "ground_truth.size()",
                   std::to_string(S.queries) + " (one entry per query)", gt.size());
  for (size_t q = 0; q < gt.size(); ++q) {
    for (int r : gt[q]) {
      LOWVIS_CHECK_ARG(r >= 0 && r < S.references, "ground_truth[" + std::to_string(q) + "]",
                       "reference indices in [0, " + std::to_string(S.references) + ")", r);
    }
  }
  for (double v : S.values) LOWVIS_CHECK_ARG(std::isfinite(v), "S", "finite similarities", v);
}

std::vector<int> TopReference(const SimilarityMatrix& S) {
  std::vector<int> top(S.queries, -1);
  for (int q = 0; q < S.queries; ++q) {
    double best = -INFINITY;
    for (int r = 0; r < S.references; ++r) {
      if (S.at(q, r) > best) {
        best = S.at(q, r);
        top[q] = r;
      }
    }
  }
  return top;
}

namespace {

bool Contains(const std::vector<int>& v, int x) { return std::find(v.begin(), v.end(), x) != v.end(); }

// Per query: is the top-1 reference correct, and its score.
void TopDecisions(const SimilarityMatrix& S, const PlaceGroundTruth& gt, std::vector<uint8_t>* correct,
                  std::vector<double>* score) {
  const std::vector<int> top = TopReference(S);
  correct->assign(S.queries, 0);
  score->assign(S.queries, 0.0);
  for (int q = 0; q < S.queries; ++q) {
    if (top[q] < 0) continue;
    (*correct)[q] = Contains(gt[q], top[q]) ? 1 : 0;
    (*score)[q] = S.at(q, top[q]);
  }
}

// numpy.linspace(start, stop, n).
std::vector<double> Linspace(double start, double stop, int n) {
  std::vector<double> v(n);
  if (n == 1) {
    v[0] = start;
    return v;
  }
  const double step = (stop - start) / (n - 1);
  for (int i = 0; i < n; ++i) v[i] = start + i * step;
  v[n - 1] = stop;
  return v;
}

}  // namespace

double RecallAtN(const SimilarityMatrix& S, const PlaceGroundTruth& gt, int n) {
  CheckPlaceInputs(S, gt);
  LOWVIS_CHECK_ARG(n >= 1, "n", ">= 1", n);
  int with_truth = 0, hits = 0;
  for (int q = 0; q < S.queries; ++q) {
    if (gt[q].empty()) continue;
    ++with_truth;
    // Rank of the best true reference: references strictly more similar, or
    // equally similar with a lower index, come first.
    int best_rank = S.references;
    for (int t : gt[q]) {
      const double s = S.at(q, t);
      int rank = 0;
      for (int r = 0; r < S.references && rank < best_rank; ++r) {
        const double v = S.at(q, r);
        if (v > s || (v == s && r < t)) ++rank;
      }
      best_rank = std::min(best_rank, rank);
    }
    if (best_rank < n) ++hits;
  }
  return with_truth > 0 ? static_cast<double>(hits) / with_truth : 0.0;
}

PrCurve VprBenchPrCurve(const SimilarityMatrix& S, const PlaceGroundTruth& gt) {
  CheckPlaceInputs(S, gt);
  std::vector<uint8_t> correct;
  std::vector<double> score;
  TopDecisions(S, gt, &correct, &score);
  PrCurve curve;
  if (S.queries == 0) {
    curve.precision = {1.0};
    curve.recall = {0.0};
    return curve;
  }
  // sklearn _binary_clf_curve: descending scores, one point per distinct score.
  std::vector<int> order(S.queries);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return score[a] > score[b]; });
  std::vector<double> tps, fps;
  double tp = 0, fp = 0;
  for (size_t i = 0; i < order.size(); ++i) {
    tp += correct[order[i]];
    fp += 1 - correct[order[i]];
    if (i + 1 == order.size() || score[order[i + 1]] != score[order[i]]) {
      tps.push_back(tp);
      fps.push_back(fp);
    }
  }
  const double total = tps.back();
  // precision_recall_curve: reversed (recall decreasing), then (P=1, R=0).
  for (size_t k = tps.size(); k-- > 0;) {
    const double ps = tps[k] + fps[k];
    curve.precision.push_back(ps > 0 ? tps[k] / ps : 0.0);
    curve.recall.push_back(total > 0 ? tps[k] / total : 1.0);
  }
  curve.precision.push_back(1.0);
  curve.recall.push_back(0.0);
  return curve;
}

double AucTrapezoid(const std::vector<double>& recall, const std::vector<double>& precision) {
  LOWVIS_CHECK_ARG(recall.size() == precision.size(), "precision.size()",
                   "recall.size() = " + std::to_string(recall.size()), precision.size());
  double area = 0;
  for (size_t i = 1; i < recall.size(); ++i) {
    area += (recall[i] - recall[i - 1]) * 0.5 * (precision[i] + precision[i - 1]);
  }
  return std::abs(area);
}

PrCurve TutorialPrCurve(const SimilarityMatrix& S, const PlaceGroundTruth& gt, TutorialMatching matching,
                        int n_thresholds) {
  CheckPlaceInputs(S, gt);
  LOWVIS_CHECK_ARG(n_thresholds >= 0, "n_thresholds", ">= 0 (0 = every distinct score)", n_thresholds);
  // The decisions: (score, is true).
  std::vector<double> score;
  std::vector<uint8_t> truth;
  double gtp = 0;
  if (matching == TutorialMatching::kSingle) {
    std::vector<uint8_t> correct;
    TopDecisions(S, gt, &correct, &score);
    truth = correct;
    for (const auto& g : gt) gtp += g.empty() ? 0 : 1;
  } else {
    score = S.values;
    truth.assign(score.size(), 0);
    for (int q = 0; q < S.queries; ++q) {
      for (int r : gt[q]) {
        uint8_t& t = truth[static_cast<size_t>(q) * S.references + r];
        if (!t) gtp += 1;
        t = 1;
      }
    }
  }
  PrCurve curve;
  curve.precision.push_back(1.0);
  curve.recall.push_back(0.0);
  if (score.empty()) return curve;
  std::vector<double> thresholds;
  if (n_thresholds > 0) {
    thresholds = Linspace(*std::max_element(score.begin(), score.end()),
                          *std::min_element(score.begin(), score.end()), n_thresholds);
  } else {
    thresholds = score;
    std::sort(thresholds.begin(), thresholds.end(), std::greater<double>());
    thresholds.erase(std::unique(thresholds.begin(), thresholds.end()), thresholds.end());
  }
  // Decisions sorted by descending score; sweep the (descending) thresholds.
  std::vector<size_t> order(score.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return score[a] > score[b]; });
  size_t next = 0;
  double tp = 0, fp = 0;
  for (double t : thresholds) {
    while (next < order.size() && score[order[next]] >= t) {
      tp += truth[order[next]];
      fp += 1 - truth[order[next]];
      ++next;
    }
    curve.precision.push_back(tp + fp > 0 ? tp / (tp + fp) : 1.0);
    curve.recall.push_back(gtp > 0 ? tp / gtp : 0.0);
  }
  return curve;
}

double RecallAt100Precision(const PrCurve& curve) {
  double best = 0;
  for (size_t i = 0; i < curve.precision.size(); ++i) {
    if (curve.precision[i] == 1.0) best = std::max(best, curve.recall[i]);
  }
  return best;
}

PlaceMetrics ComputePlaceMetrics(const SimilarityMatrix& S, const PlaceGroundTruth& gt) {
  PlaceMetrics m;
  m.recall_at_1 = RecallAtN(S, gt, 1);
  m.recall_at_5 = RecallAtN(S, gt, 5);
  m.recall_at_10 = RecallAtN(S, gt, 10);
  m.recall_at_20 = RecallAtN(S, gt, 20);
  const PrCurve vb = VprBenchPrCurve(S, gt);
  m.auc_pr_vprbench = AucTrapezoid(vb.recall, vb.precision);
  // VPR-Bench: P_R0 = precision at the lowest non-zero recall (precision[-2]);
  // R_P100 = recall at the first index (highest recall) with precision 1.
  const double p_r0 = vb.precision.size() >= 2 ? vb.precision[vb.precision.size() - 2] : 0.0;
  double r_p100 = 0;
  if (p_r0 >= 1.0) {
    for (size_t i = 0; i < vb.precision.size(); ++i) {
      if (vb.precision[i] == 1.0) {
        r_p100 = vb.recall[i];
        break;
      }
    }
  }
  m.r_at_100p_vprbench = r_p100;
  m.extended_precision = p_r0 >= 1.0 ? 0.5 * (p_r0 + r_p100) : 0.0;
  const PrCurve single = TutorialPrCurve(S, gt, TutorialMatching::kSingle, 100);
  m.auc_pr_tutorial_single = AucTrapezoid(single.recall, single.precision);
  m.r_at_100p_tutorial_single = RecallAt100Precision(single);
  const PrCurve multi = TutorialPrCurve(S, gt, TutorialMatching::kMulti, 100);
  m.auc_pr_tutorial_multi = AucTrapezoid(multi.recall, multi.precision);
  m.r_at_100p_tutorial_multi = RecallAt100Precision(multi);
  const PrCurve exact = TutorialPrCurve(S, gt, TutorialMatching::kSingle, 0);
  m.auc_pr_exact_single = AucTrapezoid(exact.recall, exact.precision);
  m.r_at_100p_exact_single = RecallAt100Precision(exact);
  return m;
}

SimilarityMatrix ReadSimilarityCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError(path, "cannot open similarity CSV");
  SimilarityMatrix S;
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.empty() || line[0] == '#' || line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::vector<double> row;
    size_t start = 0;
    while (start <= line.size()) {
      const size_t comma = line.find(',', start);
      const std::string cell = line.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
      char* end = nullptr;
      const double v = std::strtod(cell.c_str(), &end);
      if (end == cell.c_str() || !std::isfinite(v) ||
          std::string(end).find_first_not_of(" \t\r") != std::string::npos) {
        internal::ThrowAtLine(path, line_number, "not a finite number: '" + cell + "'");
      }
      row.push_back(v);
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
    if (S.queries == 0) {
      S.references = static_cast<int>(row.size());
    } else if (static_cast<int>(row.size()) != S.references) {
      internal::ThrowAtLine(path, line_number,
                            "expected " + std::to_string(S.references) + " values, got " + std::to_string(row.size()));
    }
    S.values.insert(S.values.end(), row.begin(), row.end());
    ++S.queries;
  }
  if (in.bad()) throw IoError(path, "read error");
  return S;
}

PlaceGroundTruth ReadPlaceGroundTruthCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw IoError(path, "cannot open ground-truth CSV");
  std::vector<std::pair<int, std::vector<int>>> entries;
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.empty() || line[0] == '#' || line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const size_t comma = line.find(',');
    if (comma == std::string::npos) internal::ThrowAtLine(path, line_number, "expected 'query,refs'");
    std::istringstream qs(line.substr(0, comma)), rs(line.substr(comma + 1));
    int q = -1;
    if (!(qs >> q) || q < 0) internal::ThrowAtLine(path, line_number, "bad query index");
    std::vector<int> refs;
    std::string tok;
    bool none = false;  // "-1": the query has no true match (VPR-Bench)
    while (rs >> tok) {
      char* end = nullptr;
      const long r = std::strtol(tok.c_str(), &end, 10);
      if (*end != '\0' || r < -1 || r > INT32_MAX) {
        internal::ThrowAtLine(path, line_number, "bad reference index '" + tok + "'");
      }
      if (r == -1) {
        none = true;
      } else {
        refs.push_back(static_cast<int>(r));
      }
    }
    if (none && !refs.empty()) internal::ThrowAtLine(path, line_number, "-1 (no match) mixed with references");
    entries.emplace_back(q, std::move(refs));
  }
  PlaceGroundTruth gt(entries.size());
  std::vector<uint8_t> seen(entries.size(), 0);
  for (auto& [q, refs] : entries) {
    if (q >= static_cast<int>(entries.size()) || seen[q]) {
      throw IoError(path, "query indices must be 0.." + std::to_string(entries.size() - 1) +
                              " each once; bad or repeated index " + std::to_string(q));
    }
    seen[q] = 1;
    gt[q] = std::move(refs);
  }
  return gt;
}

}  // namespace lowvis
