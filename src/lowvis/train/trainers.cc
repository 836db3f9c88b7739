#include "lowvis/train/trainers.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <map>
#include <numeric>
#include <stdexcept>
#include <utility>

#include "lowvis/core/error.h"
#include "lowvis/core/parallel.h"
#include "lowvis/core/rng.h"
#include "lowvis/core/timer.h"
#include "lowvis/features/learned/box_descriptor.h"
#include "lowvis/features/learned/hashsift.h"
#include "lowvis/match/hamming.h"

namespace lowvis {

void TrainingOptions::Validate() const {
  LOWVIS_CHECK_ARG(bits == 256 || bits == 512, "bits", "256 or 512", bits);
  LOWVIS_CHECK_ARG(threads >= 0, "threads", ">= 0", threads);
  LOWVIS_CHECK_ARG(pairs >= 10, "pairs", ">= 10", pairs);
  LOWVIS_CHECK_ARG(candidate_pairs >= 1, "candidate_pairs", ">= 1", candidate_pairs);
  LOWVIS_CHECK_ARG(gamma >= 0, "gamma", ">= 0", gamma);
  LOWVIS_CHECK_ARG(hard_negatives >= 0 && hard_negatives <= 1, "hard_negatives", "in [0, 1]", hard_negatives);
  LOWVIS_CHECK_ARG(
      positive_weight > 0 && positive_weight < 1, "positive_weight", "in (0, 1)", positive_weight);
  LOWVIS_CHECK_ARG(remine_every >= 1, "remine_every", ">= 1", remine_every);
  LOWVIS_CHECK_ARG(
      threshold_steps >= 1 && threshold_steps <= 100, "threshold_steps", "in [1, 100]", threshold_steps);
  LOWVIS_CHECK_ARG(triplets >= 10, "triplets", ">= 10", triplets);
  LOWVIS_CHECK_ARG(negative_candidates >= 1, "negative_candidates", ">= 1", negative_candidates);
  LOWVIS_CHECK_ARG(same_image_negatives >= 0 && same_image_negatives <= 1,
                   "same_image_negatives",
                   "in [0, 1]",
                   same_image_negatives);
  LOWVIS_CHECK_ARG(lr > 0, "lr", "> 0", lr);
  LOWVIS_CHECK_ARG(steps >= 1 && batch >= 8, "steps/batch", "steps >= 1, batch >= 8", batch);
  LOWVIS_CHECK_ARG(validate_every >= 1, "validate_every", ">= 1", validate_every);
}

namespace {

// One-line progress bar with ETA on stderr.
class Progress {
 public:
  Progress(bool on, std::string what, int total) : on_(on), what_(std::move(what)), total_(total) {}
  void Update(int done, const std::string& note) {
    if (!on_) return;
    const double el = timer_.ElapsedMs() / 1000.0;
    const double eta = done > 0 ? el * (total_ - done) / done : 0;
    const int width = 30, fill = total_ > 0 ? width * done / total_ : width;
    std::string bar(static_cast<size_t>(fill), '=');
    bar.resize(static_cast<size_t>(width), ' ');
    std::fprintf(stderr,
                 "\r%s [%s] %d/%d  %.0fs elapsed, ETA %.0fs  %s   ",
                 what_.c_str(),
                 bar.c_str(),
                 done,
                 total_,
                 el,
                 eta,
                 note.c_str());
    if (done >= total_) std::fprintf(stderr, "\n");
    std::fflush(stderr);
  }
  void Line(const std::string& text) {
    if (!on_) return;
    std::fprintf(stderr, "\r%s\n", text.c_str());
  }

 private:
  bool on_;
  std::string what_;
  int total_;
  Timer timer_;
};

std::string ScoresText(const PatchScores& s) {
  char buf[160];
  std::snprintf(
      buf, sizeof(buf), "val FPR95 %.3f AP %.3f mAP %.3f", s.fpr95, s.verification_ap, s.matching_map);
  return buf;
}

// A candidate with precomputed integral offsets (33x33 patch integral).
struct Candidate {
  BoxFeature f;
  int o1[4], o2[4];  // (y0,x0) (y0,x1) (y1,x0) (y1,x1) offsets
  float scale;       // Q / area
};

Candidate MakeCandidate(const BoxFeature& f, float q) {
  Candidate c;
  c.f = f;
  auto offs = [](int x, int y, int r, int* o) {
    const int x0 = x - r, x1 = x + r + 1, y0 = y - r, y1 = y + r + 1;
    o[0] = y0 * 33 + x0;
    o[1] = y0 * 33 + x1;
    o[2] = y1 * 33 + x0;
    o[3] = y1 * 33 + x1;
  };
  offs(f.x1, f.y1, f.r, c.o1);
  offs(f.x2, f.y2, f.r, c.o2);
  c.scale = q / static_cast<float>((2 * f.r + 1) * (2 * f.r + 1));
  return c;
}

std::vector<BoxFeature> DrawCandidates(Rng& rng, int pairs) {
  std::vector<BoxFeature> out;
  for (int k = 0; k < pairs; ++k) {
    int x1, y1, x2, y2;
    do {
      x1 = rng.UniformInt(1, 30);
      y1 = rng.UniformInt(1, 30);
      x2 = rng.UniformInt(1, 30);
      y2 = rng.UniformInt(1, 30);
    } while (x1 == x2 && y1 == y2);
    for (int r = 1; r <= 7; ++r) {
      BoxFeature f{x1, y1, x2, y2, r, 0.0f};
      if (IsValidBoxFeature(f)) out.push_back(f);
    }
  }
  return out;
}

void PatchIntegral(const cv::Mat& patches, int i, int32_t* I) {
  std::memset(I, 0, sizeof(int32_t) * 33);
  for (int y = 0; y < 32; ++y) {
    const uint8_t* row = patches.ptr<uint8_t>(32 * i + y);
    int32_t acc = 0;
    I[(y + 1) * 33] = 0;
    for (int x = 0; x < 32; ++x) {
      acc += row[x];
      I[(y + 1) * 33 + x + 1] = I[y * 33 + x + 1] + acc;
    }
  }
}

// resp[c * n + k] = round(Q * response of candidate c on patch idx[k]).
void ComputeResponses(const cv::Mat& patches,
                      const std::vector<int>& idx,
                      const std::vector<Candidate>& cands,
                      int threads,
                      std::vector<int16_t>* resp) {
  const int n = static_cast<int>(idx.size()), nc = static_cast<int>(cands.size());
  resp->assign(static_cast<size_t>(n) * static_cast<size_t>(nc), 0);
  constexpr int kTile = 64;
  const int tiles = (n + kTile - 1) / kTile;
  ParallelFor(0, tiles, threads, [&](int t) {
    int32_t I[33 * 33];
    const int end = std::min(n, (t + 1) * kTile);
    for (int k = t * kTile; k < end; ++k) {
      PatchIntegral(patches, idx[static_cast<size_t>(k)], I);
      int16_t* out = resp->data() + k;
      for (int c = 0; c < nc; ++c) {
        const Candidate& cd = cands[static_cast<size_t>(c)];
        const int32_t s1 = I[cd.o1[3]] - I[cd.o1[1]] - I[cd.o1[2]] + I[cd.o1[0]];
        const int32_t s2 = I[cd.o2[3]] - I[cd.o2[1]] - I[cd.o2[2]] + I[cd.o2[0]];
        out[static_cast<size_t>(c) * n] =
            static_cast<int16_t>(std::floor(static_cast<float>(s1 - s2) * cd.scale + 0.5f));
      }
    }
  });
}

// Unique patch indices of a list and the position of each patch in it.
std::vector<int> Unique(const std::vector<int>& a, const std::vector<int>& b, std::vector<int>* pos, int n) {
  pos->assign(static_cast<size_t>(n), -1);
  std::vector<int> out;
  for (const std::vector<int>* v : {&a, &b}) {
    for (int i : *v) {
      if ((*pos)[static_cast<size_t>(i)] < 0) {
        (*pos)[static_cast<size_t>(i)] = static_cast<int>(out.size());
        out.push_back(i);
      }
    }
  }
  return out;
}

BoxTable MakeTable(const std::string& kind, int bits, const std::vector<BoxFeature>& features) {
  BoxTable t;
  t.kind = kind;
  t.bits = bits;
  t.name = kind + "-" + std::to_string(bits);
  t.features = features;
  return t;
}

// Sets bit `bit` of every training patch's code under feature f (the exact
// extraction rule: box sums compared with threshold x area).
void AddBit(const PatchSet& train, const BoxFeature& f, int bit, int threads, cv::Mat* codes) {
  const int P = train.size();
  ParallelFor(0, (P + 255) / 256, threads, [&](int blk) {
    const int end = std::min(P, (blk + 1) * 256);
    const double area = (2.0 * f.r + 1) * (2.0 * f.r + 1);
    for (int i = blk * 256; i < end; ++i) {
      const cv::Mat patch = train.Patch(i);
      int64_t s1 = 0, s2 = 0;
      for (int dy = -f.r; dy <= f.r; ++dy) {
        const uint8_t* r1 = patch.ptr<uint8_t>(f.y1 + dy);
        const uint8_t* r2 = patch.ptr<uint8_t>(f.y2 + dy);
        for (int dx = -f.r; dx <= f.r; ++dx) {
          s1 += r1[f.x1 + dx];
          s2 += r2[f.x2 + dx];
        }
      }
      if (static_cast<double>(s1 - s2) <= static_cast<double>(f.threshold) * area) {
        codes->at<uint8_t>(i, bit / 8) |= static_cast<uint8_t>(1u << (7 - bit % 8));
      }
    }
  });
}

// Hamming distance between the code rows i and j (the dispatched kernel of
// lowvis/match/hamming.h; codes have bits/8 bytes = whole 64-bit words).
int CodeHamming(const cv::Mat& codes, int i, int j) {
  const int words = codes.cols / 8;
  const auto* rows = reinterpret_cast<const uint64_t*>(codes.data);
  const auto id = static_cast<uint32_t>(j);
  uint32_t d = 0;
  HammingGather(rows, words, &id, 1, rows + static_cast<size_t>(i) * static_cast<size_t>(words), &d);
  return static_cast<int>(d);
}

// The best threshold of one candidate from its score differences per
// response bin: the running sum base + diff[0..t] is scanned for its maximum
// (`maximise`) or minimum; the threshold is the bin minus `offset`.
std::pair<double, int> BestThreshold(
    const std::vector<double>& diff, double base, int bins, int offset, bool maximise) {
  double acc = base, best = maximise ? -1e300 : 1e300;
  int bt = 0;
  for (int t = 0; t < bins - 1; ++t) {
    acc += diff[static_cast<size_t>(t)];
    if (maximise ? acc > best : acc < best) {
      best = acc;
      bt = t - offset;
    }
  }
  return {best, bt};
}

// The index of the best candidate (by `score`, higher when `maximise`) whose
// feature with its threshold is not selected yet; std::runtime_error when
// every candidate is (the pool is too small for the bits asked for).
size_t PickCandidate(const std::vector<Candidate>& cands,
                     const std::vector<int>& best_t,
                     const std::vector<double>& score,
                     const std::vector<BoxFeature>& selected,
                     float q,
                     bool maximise) {
  int bc = -1;
  for (size_t c = 0; c < cands.size(); ++c) {
    BoxFeature f = cands[c].f;
    f.threshold = (static_cast<float>(best_t[c]) + 0.5f) / q;
    if (std::find(selected.begin(), selected.end(), f) != selected.end()) continue;
    const auto b = static_cast<size_t>(bc);
    if (bc < 0 || (maximise ? score[c] > score[b] : score[c] < score[b])) bc = static_cast<int>(c);
  }
  if (bc < 0) {
    throw std::runtime_error("training: all " + std::to_string(cands.size()) +
                             " candidate features of this bit are already selected; raise --candidates");
  }
  return static_cast<size_t>(bc);
}

}  // namespace

bool NegativeFromAnchorImage(int k, double share) {
  return std::ceil(static_cast<double>(k + 1) * share) > std::ceil(static_cast<double>(k) * share);
}

namespace {

// NegativeFromAnchorImage for k = 0 .. n-1, computed once per training run
// rather than per candidate of every pool (about 80 M candidates per
// re-mining of BEBLID with 2048-candidate pools).
std::vector<char> AnchorImageMask(int n, double share) {
  std::vector<char> mask(static_cast<size_t>(n));
  for (int k = 0; k < n; ++k) mask[static_cast<size_t>(k)] = NegativeFromAnchorImage(k, share) ? 1 : 0;
  return mask;
}

}  // namespace

cv::Mat PartialBoxDescriptors(const PatchSet& set, const std::vector<BoxFeature>& features) {
  const int bits = features.size() <= 256 ? 256 : 512;
  std::vector<BoxFeature> padded = features;
  while (static_cast<int>(padded.size()) < bits) padded.push_back({1, 1, 2, 2, 1, -1e6f});  // always 0
  cv::Mat d;
  ComputeBoxDescriptorsFromPatches(set.patches, MakeTable("bad", bits, padded), &d);
  return d;
}

PatchPairs ValidationPairs(const PatchSet& set, uint64_t seed) {
  const int pos = std::min(5000, std::max(1, set.size() / 2));
  return SamplePairs(set, pos, 5 * pos, seed);
}

BoxTable TrainBeblid(const PatchSet& train,
                     const PatchSet* validation,
                     const TrainingOptions& o,
                     TrainingLog* log) {
  o.Validate();
  LOWVIS_CHECK_ARG(log != nullptr, "log", "non-null", "nullptr");
  Timer timer;
  Rng rng(o.seed);
  // Pairs: positives, then 4x negatives among the same patches (20 % positives).
  PatchPairs pairs = SamplePairs(train, o.pairs, 0, o.seed + 1);
  LOWVIS_CHECK_ARG(pairs.size() > 0, "training set", "patches seen in two views", 0);
  std::vector<int> pool = pairs.a;
  pool.insert(pool.end(), pairs.b.begin(), pairs.b.end());
  std::sort(pool.begin(), pool.end());
  pool.erase(std::unique(pool.begin(), pool.end()), pool.end());
  std::map<int, std::vector<int>> pool_by_image;
  for (int i : pool) pool_by_image[train.image[static_cast<size_t>(i)]].push_back(i);
  const int negatives = 4 * pairs.size();
  for (int k = 0; k < negatives; ++k) {
    const int a = pool[static_cast<size_t>(rng.UniformInt(0, static_cast<int>(pool.size()) - 1))];
    const std::vector<int>& same = pool_by_image[train.image[static_cast<size_t>(a)]];
    const int b = NegativeFromAnchorImage(k, o.same_image_negatives)
                      ? same[static_cast<size_t>(rng.UniformInt(0, static_cast<int>(same.size()) - 1))]
                      : pool[static_cast<size_t>(rng.UniformInt(0, static_cast<int>(pool.size()) - 1))];
    if (train.point[static_cast<size_t>(a)] == train.point[static_cast<size_t>(b)]) continue;
    pairs.a.push_back(a);
    pairs.b.push_back(b);
    pairs.label.push_back(-1);
  }
  std::vector<int> pos, idx;
  const int np = pairs.size();
  std::vector<int> pa(static_cast<size_t>(np)), pb(static_cast<size_t>(np));
  auto index_pairs = [&]() {
    idx = Unique(pairs.a, pairs.b, &pos, train.size());
    for (int i = 0; i < np; ++i) {
      pa[static_cast<size_t>(i)] = pos[static_cast<size_t>(pairs.a[static_cast<size_t>(i)])];
      pb[static_cast<size_t>(i)] = pos[static_cast<size_t>(pairs.b[static_cast<size_t>(i)])];
    }
  };
  index_pairs();
  // Class-balanced initial weights.
  std::vector<double> w(static_cast<size_t>(np)), w0;
  const int npos = static_cast<int>(std::count(pairs.label.begin(), pairs.label.end(), 1));
  const double wp = o.positive_weight;
  for (int i = 0; i < np; ++i)
    w[static_cast<size_t>(i)] = pairs.label[static_cast<size_t>(i)] > 0 ? wp / npos : (1 - wp) / (np - npos);
  w0 = w;
  const double gamma = o.gamma > 0 ? o.gamma : 2.8 / o.bits;
  // Hard negatives: the last `hard` pairs, re-mined under the current codes.
  const int hard = static_cast<int>(std::lround(o.hard_negatives * (np - npos)));
  const int P = train.size();
  std::map<int, std::vector<int>> by_image;
  for (int i = 0; i < P; ++i) by_image[train.image[static_cast<size_t>(i)]].push_back(i);
  cv::Mat codes;
  if (hard > 0) codes = cv::Mat(P, o.bits / 8, CV_8U, cv::Scalar(0));
  std::vector<std::vector<int>> cand_neg;
  const std::vector<char> from_image = AnchorImageMask(o.negative_candidates, o.same_image_negatives);
  auto remine = [&](int bits_so_far) {
    // Anchors and candidate pools drawn on this thread (determinism).
    cand_neg.assign(static_cast<size_t>(hard), {});
    std::vector<int> anchors(static_cast<size_t>(hard));
    for (int h = 0; h < hard; ++h) {
      const int a = pool[static_cast<size_t>(rng.UniformInt(0, static_cast<int>(pool.size()) - 1))];
      anchors[static_cast<size_t>(h)] = a;
      const std::vector<int>& same = by_image[train.image[static_cast<size_t>(a)]];
      std::vector<int>& cn = cand_neg[static_cast<size_t>(h)];
      for (int k = 0; k < o.negative_candidates; ++k) {
        const int c = from_image[static_cast<size_t>(k)] != 0
                          ? same[static_cast<size_t>(rng.UniformInt(0, static_cast<int>(same.size()) - 1))]
                          : rng.UniformInt(0, P - 1);
        if (train.point[static_cast<size_t>(c)] != train.point[static_cast<size_t>(a)]) cn.push_back(c);
      }
    }
    ParallelFor(0, hard, o.threads, [&](int h) {
      const int a = anchors[static_cast<size_t>(h)];
      const std::vector<int>& cn = cand_neg[static_cast<size_t>(h)];
      const size_t slot = static_cast<size_t>(np - hard + h);
      if (cn.empty()) return;  // keep the previous negative
      int best = cn[0], bd = CodeHamming(codes, a, cn[0]);
      for (size_t k = 1; k < cn.size(); ++k) {
        const int d = CodeHamming(codes, a, cn[k]);
        if (d < bd) {
          bd = d;
          best = cn[k];
        }
      }
      pairs.a[slot] = a;
      pairs.b[slot] = best;
    });
    index_pairs();
    // Boosting weights of the current margins: sum_k h_k(x) h_k(y) = K - 2 d.
    double sum = 0;
    for (int i = 0; i < np; ++i) {
      const int d = CodeHamming(codes, pairs.a[static_cast<size_t>(i)], pairs.b[static_cast<size_t>(i)]);
      w[static_cast<size_t>(i)] =
          w0[static_cast<size_t>(i)] *
          std::exp(-gamma * pairs.label[static_cast<size_t>(i)] * (bits_so_far - 2.0 * d));
      sum += w[static_cast<size_t>(i)];
    }
    for (double& x : w) x /= sum;
    return std::log(sum);
  };
  const int kQ = o.threshold_steps, kOff = 255 * kQ, kBins = 2 * kOff + 1;
  PatchPairs val_pairs;
  if (validation) val_pairs = ValidationPairs(*validation, o.seed + 7);
  std::vector<BoxFeature> selected;
  std::vector<int16_t> resp;
  std::vector<double> signed_w(static_cast<size_t>(np));  // w_i l_i x the class scale
  Progress progress(o.progress, "beblid-" + std::to_string(o.bits), o.bits);
  std::string note;
  double log_z = 0;  // log of sum_i w0_i exp(-gamma l_i m_i) after re-mining
  for (int it = 0; it < o.bits; ++it) {
    if (hard > 0 && it > 0 && it % o.remine_every == 0) log_z = remine(it);
    std::vector<Candidate> cands;
    for (const BoxFeature& f : DrawCandidates(rng, o.candidate_pairs)) cands.push_back(MakeCandidate(f, kQ));
    ComputeResponses(train.patches, idx, cands, o.threads, &resp);
    const int n = static_cast<int>(idx.size());
    std::vector<double> best_score(cands.size(), -1e300);
    std::vector<int> best_t(cands.size(), 0);
    // Youden's index: each class's weights scaled to sum 1, so the score is
    // TPR - FPR + constant whatever share of the weight a class has drifted to.
    double class_scale[2] = {1.0, 1.0};  // [negatives, positives]
    if (o.youden) {
      double sum[2] = {0.0, 0.0};
      for (int i = 0; i < np; ++i) sum[pairs.label[static_cast<size_t>(i)] > 0] += w[static_cast<size_t>(i)];
      for (int k = 0; k < 2; ++k) class_scale[k] = sum[k] > 0 ? 1.0 / sum[k] : 0.0;
    }
    // The signed, scaled pair weights, formed once per bit for every candidate.
    for (int i = 0; i < np; ++i) {
      const int l = pairs.label[static_cast<size_t>(i)];
      signed_w[static_cast<size_t>(i)] = w[static_cast<size_t>(i)] * l * class_scale[l > 0];
    }
    ParallelFor(0, static_cast<int>(cands.size()), o.threads, [&](int c) {
      std::vector<double> diff(kBins + 1, 0.0);
      const int16_t* r = resp.data() + static_cast<size_t>(c) * n;
      double base = 0;
      for (int i = 0; i < np; ++i) {
        const int qa = r[pa[static_cast<size_t>(i)]], qb = r[pb[static_cast<size_t>(i)]];
        const double wl = signed_w[static_cast<size_t>(i)];
        base += wl;
        diff[static_cast<size_t>(std::min(qa, qb) + kOff)] -= 2 * wl;
        diff[static_cast<size_t>(std::max(qa, qb) + kOff)] += 2 * wl;
      }
      const auto [best, bt] = BestThreshold(diff, base, kBins, kOff, true);
      best_score[static_cast<size_t>(c)] = best;
      best_t[static_cast<size_t>(c)] = bt;
    });
    const size_t bc = PickCandidate(cands, best_t, best_score, selected, kQ, true);
    BoxFeature f = cands[bc].f;
    f.threshold = (static_cast<float>(best_t[bc]) + 0.5f) / kQ;
    selected.push_back(f);
    // AdaBoost update with the shared weight.
    const int16_t* r = resp.data() + bc * idx.size();
    const int t = best_t[bc];
    double sum = 0, loss = 0;
    for (int i = 0; i < np; ++i) {
      const int ha = r[pa[static_cast<size_t>(i)]] <= t ? 1 : -1,
                hb = r[pb[static_cast<size_t>(i)]] <= t ? 1 : -1;
      w[static_cast<size_t>(i)] *= std::exp(-gamma * pairs.label[static_cast<size_t>(i)] * ha * hb);
      sum += w[static_cast<size_t>(i)];
    }
    for (double& x : w) x /= sum;
    // Exponential loss of the current model (relative to the start), tracked as log-sum.
    if (hard > 0) {
      log_z += std::log(sum);
      loss = log_z;
      AddBit(train, f, it, o.threads, &codes);
    } else {
      loss = (log->loss.empty() ? 0.0 : log->loss.back()) + std::log(sum);
    }
    log->loss.push_back(loss);
    if (validation && ((it + 1) % o.validate_every == 0 || it + 1 == o.bits)) {
      const PatchScores s = EvaluatePatchDescriptors(
          PartialBoxDescriptors(*validation, selected), *validation, val_pairs, o.threads);
      log->validation.push_back({it + 1, s});
      note = ScoresText(s);
      progress.Line("beblid bit " + std::to_string(it + 1) + ": " + note);
    }
    progress.Update(it + 1, note);
  }
  log->seconds = timer.ElapsedMs() / 1000.0;
  return MakeTable("beblid", o.bits, selected);
}

BoxTable TrainBad(const PatchSet& train,
                  const PatchSet* validation,
                  const TrainingOptions& o,
                  TrainingLog* log) {
  o.Validate();
  LOWVIS_CHECK_ARG(log != nullptr, "log", "non-null", "nullptr");
  Timer timer;
  Rng rng(o.seed);
  const int P = train.size();
  // Positive groups and per-image lists for negatives.
  std::map<int, std::vector<int>> by_point, by_image;
  for (int i = 0; i < P; ++i) {
    by_point[train.point[static_cast<size_t>(i)]].push_back(i);
    by_image[train.image[static_cast<size_t>(i)]].push_back(i);
  }
  std::vector<const std::vector<int>*> groups;
  for (const auto& kv : by_point) {
    if (kv.second.size() >= 2) groups.push_back(&kv.second);
  }
  LOWVIS_CHECK_ARG(!groups.empty(), "training set", "patches seen in two views", 0);
  constexpr int kQ = 10, kOff = 255 * kQ, kBins = 2 * kOff + 1;
  const int bytes = o.bits / 8;
  cv::Mat codes(P, bytes, CV_8U, cv::Scalar(0));  // current descriptors of every training patch
  auto hamming = [&](int i, int j) {
    const uint64_t* a = codes.ptr<uint64_t>(i);
    const uint64_t* b = codes.ptr<uint64_t>(j);
    int d = 0;
    for (int k = 0; k < bytes / 8; ++k) d += __builtin_popcountll(a[k] ^ b[k]);
    return d;
  };
  const double beta = o.lr;
  auto softplus = [](double x) { return x > 30 ? x : std::log1p(std::exp(x)); };
  PatchPairs val_pairs;
  if (validation) val_pairs = ValidationPairs(*validation, o.seed + 7);
  std::vector<BoxFeature> selected;
  std::vector<int16_t> resp;
  Progress progress(o.progress, "bad-" + std::to_string(o.bits), o.bits);
  std::string note;
  const int T = o.triplets;
  std::vector<int> ta(static_cast<size_t>(T)), tp(static_cast<size_t>(T)), tn(static_cast<size_t>(T));
  std::vector<std::vector<int>> cand_neg(static_cast<size_t>(T));
  const std::vector<char> from_image = AnchorImageMask(o.negative_candidates, o.same_image_negatives);
  for (int it = 0; it < o.bits; ++it) {
    // Triplets with their negative pools (drawn on this thread for determinism).
    for (int t = 0; t < T; ++t) {
      const std::vector<int>& g =
          *groups[static_cast<size_t>(rng.UniformInt(0, static_cast<int>(groups.size()) - 1))];
      const int x = rng.UniformInt(0, static_cast<int>(g.size()) - 1);
      int y = rng.UniformInt(0, static_cast<int>(g.size()) - 2);
      if (y >= x) ++y;
      ta[static_cast<size_t>(t)] = g[static_cast<size_t>(x)];
      tp[static_cast<size_t>(t)] = g[static_cast<size_t>(y)];
      std::vector<int>& cn = cand_neg[static_cast<size_t>(t)];
      cn.clear();
      const std::vector<int>& same = by_image[train.image[static_cast<size_t>(ta[static_cast<size_t>(t)])]];
      for (int k = 0; k < o.negative_candidates; ++k) {
        const int c = from_image[static_cast<size_t>(k)] != 0
                          ? same[static_cast<size_t>(rng.UniformInt(0, static_cast<int>(same.size()) - 1))]
                          : rng.UniformInt(0, P - 1);
        if (train.point[static_cast<size_t>(c)] !=
            train.point[static_cast<size_t>(ta[static_cast<size_t>(t)])])
          cn.push_back(c);
      }
      // Every candidate was the anchor's point: the next patch stands in.
      if (cn.empty()) cn.push_back((ta[static_cast<size_t>(t)] + 1) % P);
    }
    // Hard negatives and anchor swap under the current descriptor.
    std::vector<int> g_cur(static_cast<size_t>(T));  // d(a,p) - d(a,n)
    ParallelFor(0, T, o.threads, [&](int t) {
      int a = ta[static_cast<size_t>(t)], p = tp[static_cast<size_t>(t)];
      int best = -1, bd = 1 << 30;
      for (int c : cand_neg[static_cast<size_t>(t)]) {
        const int d = std::min(hamming(a, c), hamming(p, c));
        if (d < bd) {
          bd = d;
          best = c;
        }
      }
      if (hamming(p, best) < hamming(a, best)) std::swap(a, p);  // anchor swap
      ta[static_cast<size_t>(t)] = a;
      tp[static_cast<size_t>(t)] = p;
      tn[static_cast<size_t>(t)] = best;
      g_cur[static_cast<size_t>(t)] = hamming(a, p) - hamming(a, best);
    });
    std::vector<double> L0(static_cast<size_t>(T)), Lp(static_cast<size_t>(T)), Lm(static_cast<size_t>(T));
    double base = 0;
    for (int t = 0; t < T; ++t) {
      const double x = g_cur[static_cast<size_t>(t)];
      L0[static_cast<size_t>(t)] = softplus(beta * x);
      Lp[static_cast<size_t>(t)] = softplus(beta * (x + 1));
      Lm[static_cast<size_t>(t)] = softplus(beta * (x - 1));
      base += L0[static_cast<size_t>(t)];
    }
    std::vector<int> all = ta;
    all.insert(all.end(), tp.begin(), tp.end());
    std::vector<int> pos;
    const std::vector<int> idx = Unique(all, tn, &pos, P);
    std::vector<Candidate> cands;
    for (const BoxFeature& f : DrawCandidates(rng, o.candidate_pairs)) cands.push_back(MakeCandidate(f, kQ));
    ComputeResponses(train.patches, idx, cands, o.threads, &resp);
    const int n = static_cast<int>(idx.size());
    std::vector<double> best_loss(cands.size(), 1e300);
    std::vector<int> best_t(cands.size(), 0);
    ParallelFor(0, static_cast<int>(cands.size()), o.threads, [&](int c) {
      std::vector<double> diff(kBins + 1, 0.0);
      const int16_t* r = resp.data() + static_cast<size_t>(c) * n;
      for (int t = 0; t < T; ++t) {
        // Responses of a (0), p (1), n (2), sorted.
        int q[3] = {r[pos[static_cast<size_t>(ta[static_cast<size_t>(t)])]],
                    r[pos[static_cast<size_t>(tp[static_cast<size_t>(t)])]],
                    r[pos[static_cast<size_t>(tn[static_cast<size_t>(t)])]]};
        int ord[3] = {0, 1, 2};
        if (q[ord[1]] < q[ord[0]]) std::swap(ord[0], ord[1]);
        if (q[ord[2]] < q[ord[1]]) std::swap(ord[1], ord[2]);
        if (q[ord[1]] < q[ord[0]]) std::swap(ord[0], ord[1]);
        auto loss_of = [&](int odd) {  // only `odd` differs from the other two
          const int dp = (odd == 0 || odd == 1) ? 1 : 0, dn = (odd == 0 || odd == 2) ? 1 : 0;
          const int delta = dp - dn;
          return delta > 0   ? Lp[static_cast<size_t>(t)]
                 : delta < 0 ? Lm[static_cast<size_t>(t)]
                             : L0[static_cast<size_t>(t)];
        };
        const double l1 = loss_of(ord[0]), l2 = loss_of(ord[2]), l0 = L0[static_cast<size_t>(t)];
        diff[static_cast<size_t>(q[ord[0]] + kOff)] += l1 - l0;
        diff[static_cast<size_t>(q[ord[1]] + kOff)] += l2 - l1;
        diff[static_cast<size_t>(q[ord[2]] + kOff)] += l0 - l2;
      }
      const auto [best, bt] = BestThreshold(diff, base, kBins, kOff, false);
      best_loss[static_cast<size_t>(c)] = best;
      best_t[static_cast<size_t>(c)] = bt;
    });
    const size_t bc = PickCandidate(cands, best_t, best_loss, selected, kQ, false);
    BoxFeature f = cands[bc].f;
    f.threshold = (static_cast<float>(best_t[bc]) + 0.5f) / kQ;
    selected.push_back(f);
    log->loss_before.push_back(base / T);
    log->loss.push_back(best_loss[bc] / T);
    // New bit for every training patch (exact extraction rule).
    AddBit(train, f, it, o.threads, &codes);
    if (validation && ((it + 1) % o.validate_every == 0 || it + 1 == o.bits)) {
      const PatchScores s = EvaluatePatchDescriptors(
          PartialBoxDescriptors(*validation, selected), *validation, val_pairs, o.threads);
      log->validation.push_back({it + 1, s});
      note = ScoresText(s);
      char buf[64];
      std::snprintf(buf, sizeof(buf), " (triplet loss %.4f)", log->loss.back());
      progress.Line("bad bit " + std::to_string(it + 1) + ": " + note + buf);
    }
    progress.Update(it + 1, note);
  }
  log->seconds = timer.ElapsedMs() / 1000.0;
  return MakeTable("bad", o.bits, selected);
}

HashSiftTable TrainHashSift(const PatchSet& train,
                            const PatchSet* validation,
                            const TrainingOptions& o,
                            TrainingLog* log) {
  o.Validate();
  LOWVIS_CHECK_ARG(log != nullptr, "log", "non-null", "nullptr");
  using Mat = Eigen::MatrixXf;
  using Vec = Eigen::VectorXf;
  Timer timer;
  Rng rng(o.seed);
  const int P = train.size(), n = o.bits;
  cv::Mat hist;
  ComputeSiftHistogramsFromPatches(train.patches, o.sigma, o.threads, &hist);
  // Standardisation z = (h - mu) / sd (folded into the table at the end).
  Vec mu = Vec::Zero(128);
  for (int i = 0; i < P; ++i) mu += Eigen::Map<const Vec>(hist.ptr<float>(i), 128);
  mu /= static_cast<float>(P);
  double var = 0;
  for (int i = 0; i < P; ++i) var += (Eigen::Map<const Vec>(hist.ptr<float>(i), 128) - mu).squaredNorm();
  const float sd = static_cast<float>(std::sqrt(var / (128.0 * P)) + 1e-6);
  Mat Z(128, P);
  for (int i = 0; i < P; ++i) Z.col(i) = (Eigen::Map<const Vec>(hist.ptr<float>(i), 128) - mu) / sd;
  // Initial projection: random Gaussian directions (LSH), unit output variance.
  Mat W(n, 128);
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < 128; ++c) W(r, c) = static_cast<float>(rng.Normal(0, 1.0 / std::sqrt(128.0)));
  }
  Vec b = Vec::Zero(n);
  Mat mW = Mat::Zero(n, 128), vW = Mat::Zero(n, 128);
  Vec mb = Vec::Zero(n), vb = Vec::Zero(n);
  std::map<int, std::vector<int>> by_point;
  for (int i = 0; i < P; ++i) by_point[train.point[static_cast<size_t>(i)]].push_back(i);
  std::vector<const std::vector<int>*> groups;
  for (const auto& kv : by_point) {
    if (kv.second.size() >= 2) groups.push_back(&kv.second);
  }
  LOWVIS_CHECK_ARG(!groups.empty(), "training set", "patches seen in two views", 0);
  auto fold = [&]() {
    HashSiftTable t;
    t.bits = n;
    t.name = "hashsift-" + std::to_string(n);
    t.sigma = o.sigma;
    t.weights.resize(static_cast<size_t>(n) * 129);
    const Mat Ws = W / sd;
    const Vec bias = b - Ws * mu;
    for (int k = 0; k < n; ++k) {
      t.weights[static_cast<size_t>(k) * 129] = bias(k);
      for (int j = 0; j < 128; ++j) t.weights[static_cast<size_t>(k) * 129 + 1 + j] = Ws(k, j);
    }
    return t;
  };
  cv::Mat val_hist;
  PatchPairs val_pairs;
  if (validation) {
    ComputeSiftHistogramsFromPatches(validation->patches, o.sigma, o.threads, &val_hist);
    val_pairs = ValidationPairs(*validation, o.seed + 7);
  }
  const int B = o.batch, NC = std::min(o.negative_candidates, P);
  const int every = std::max(1, o.steps / 16);
  Progress progress(o.progress, "hashsift-" + std::to_string(n), o.steps);
  std::string note;
  const float beta1 = 0.9f, beta2 = 0.999f, eps = 1e-8f;
  for (int step = 0; step < o.steps; ++step) {
    std::vector<int> ia(static_cast<size_t>(B)), ip(static_cast<size_t>(B)), cn(static_cast<size_t>(NC));
    for (int t = 0; t < B; ++t) {
      const std::vector<int>& g =
          *groups[static_cast<size_t>(rng.UniformInt(0, static_cast<int>(groups.size()) - 1))];
      const int x = rng.UniformInt(0, static_cast<int>(g.size()) - 1);
      int y = rng.UniformInt(0, static_cast<int>(g.size()) - 2);
      if (y >= x) ++y;
      ia[static_cast<size_t>(t)] = g[static_cast<size_t>(x)];
      ip[static_cast<size_t>(t)] = g[static_cast<size_t>(y)];
    }
    for (int k = 0; k < NC; ++k) cn[static_cast<size_t>(k)] = rng.UniformInt(0, P - 1);
    Mat Za(128, B), Zp(128, B), Zc(128, NC);
    for (int t = 0; t < B; ++t) {
      Za.col(t) = Z.col(ia[static_cast<size_t>(t)]);
      Zp.col(t) = Z.col(ip[static_cast<size_t>(t)]);
    }
    for (int k = 0; k < NC; ++k) Zc.col(k) = Z.col(cn[static_cast<size_t>(k)]);
    const Mat Ya = (W * Za).colwise() + b, Yp = (W * Zp).colwise() + b, Yc = (W * Zc).colwise() + b;
    // Binary codes (+-1) for mining: Hamming = (n - sa.sc) / 2.
    const Mat Sa = Ya.unaryExpr([](float v) { return v > 0 ? 1.0f : -1.0f; });
    const Mat Sp = Yp.unaryExpr([](float v) { return v > 0 ? 1.0f : -1.0f; });
    const Mat Sc = Yc.unaryExpr([](float v) { return v > 0 ? 1.0f : -1.0f; });
    const Mat dots_a = Sc.transpose() * Sa, dots_p = Sc.transpose() * Sp;  // NC x B (larger = closer)
    Mat Zn(128, B);
    std::vector<int> swap(static_cast<size_t>(B), 0);
    for (int t = 0; t < B; ++t) {
      int best = -1;
      float bd = -1e30f;
      for (int k = 0; k < NC; ++k) {
        if (train.point[static_cast<size_t>(cn[static_cast<size_t>(k)])] ==
            train.point[static_cast<size_t>(ia[static_cast<size_t>(t)])])
          continue;
        const float d = std::max(dots_a(k, t), dots_p(k, t));
        if (d > bd) {
          bd = d;
          best = k;
        }
      }
      if (best < 0) best = 0;
      swap[static_cast<size_t>(t)] = dots_p(best, t) > dots_a(best, t);
      Zn.col(t) = Zc.col(best);
    }
    // Anchor swap: the positive acts as anchor where it is closer to the negative.
    Mat ZA = Za, ZP = Zp;
    for (int t = 0; t < B; ++t) {
      if (swap[static_cast<size_t>(t)]) {
        ZA.col(t) = Zp.col(t);
        ZP.col(t) = Za.col(t);
      }
    }
    const Mat UA = ((W * ZA).colwise() + b).array().tanh().matrix();
    const Mat UP = ((W * ZP).colwise() + b).array().tanh().matrix();
    const Mat UN = ((W * Zn).colwise() + b).array().tanh().matrix();
    Mat gA = Mat::Zero(n, B), gP = Mat::Zero(n, B), gN = Mat::Zero(n, B);
    double loss = 0;
    const float inv = 1.0f / (2.0f * n);
    for (int t = 0; t < B; ++t) {
      const float dap = 0.5f - UA.col(t).dot(UP.col(t)) * inv;
      const float dan = 0.5f - UA.col(t).dot(UN.col(t)) * inv;
      const float l = static_cast<float>(o.margin) + dap - dan;
      if (l <= 0) continue;
      loss += l;
      gA.col(t) = (UN.col(t) - UP.col(t)) * inv;
      gP.col(t) = -UA.col(t) * inv;
      gN.col(t) = UA.col(t) * inv;
    }
    loss /= B;
    log->loss.push_back(loss);
    const Mat dA = gA.cwiseProduct((1.0f - UA.array().square()).matrix());
    const Mat dP = gP.cwiseProduct((1.0f - UP.array().square()).matrix());
    const Mat dN = gN.cwiseProduct((1.0f - UN.array().square()).matrix());
    const Mat gW = (dA * ZA.transpose() + dP * ZP.transpose() + dN * Zn.transpose()) / static_cast<float>(B);
    const Vec gb = (dA.rowwise().sum() + dP.rowwise().sum() + dN.rowwise().sum()) / static_cast<float>(B);
    mW = beta1 * mW + (1 - beta1) * gW;
    vW = beta2 * vW + (1 - beta2) * gW.cwiseProduct(gW);
    mb = beta1 * mb + (1 - beta1) * gb;
    vb = beta2 * vb + (1 - beta2) * gb.cwiseProduct(gb);
    const float c1 = 1 - std::pow(beta1, static_cast<float>(step + 1)),
                c2 = 1 - std::pow(beta2, static_cast<float>(step + 1));
    const float lr = static_cast<float>(o.lr);
    W -= (lr * (mW / c1).array() / ((vW / c2).array().sqrt() + eps)).matrix();
    b -= (lr * (mb / c1).array() / ((vb / c2).array().sqrt() + eps)).matrix();
    if (validation && ((step + 1) % every == 0 || step + 1 == o.steps)) {
      cv::Mat d;
      ProjectHashSift(val_hist, fold(), o.threads, &d);
      const PatchScores s = EvaluatePatchDescriptors(d, *validation, val_pairs, o.threads);
      log->validation.push_back({step + 1, s});
      note = ScoresText(s);
      char buf[64];
      std::snprintf(buf, sizeof(buf), " (triplet loss %.4f)", loss);
      progress.Line("hashsift step " + std::to_string(step + 1) + ": " + note + buf);
    }
    progress.Update(step + 1, note);
  }
  log->seconds = timer.ElapsedMs() / 1000.0;
  return fold();
}

}  // namespace lowvis
