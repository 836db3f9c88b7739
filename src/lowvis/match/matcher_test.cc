// Tests of the brute-force matchers against the naive reference, for every
// kernel this CPU has (those it lacks are reported: Kernels()) and several
// thread counts, and of the filters and input checks. No timing is asserted.
#include "lowvis/match/matcher.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <functional>
#include <iostream>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/features2d.hpp>

#include "lowvis/core/cpu.h"
#include "lowvis/core/rng.h"
#include "lowvis/match/internal/naive.h"
#include "lowvis/match/testing/random_descriptors.h"

namespace lowvis {
namespace {

using Knn = std::vector<std::vector<cv::DMatch>>;

using test_util::RandomBinary;

// Rows drawn from `distinct` random rows: many exact ties.
cv::Mat FromSmallSet(int rows, int bytes, int distinct, uint64_t seed) {
  const cv::Mat pool = RandomBinary(distinct, bytes, seed);
  cv::Mat m(rows, bytes, CV_8UC1);
  Rng rng(seed + 1000);
  for (int r = 0; r < rows; ++r) pool.row(rng.UniformInt(0, distinct - 1)).copyTo(m.row(r));
  return m;
}

// Rows that differ from `base` rows by a few random bit flips (close ties).
cv::Mat FlipBits(const cv::Mat& base, int flips, uint64_t seed) {
  cv::Mat m = base.clone();
  Rng rng(seed);
  for (int r = 0; r < m.rows; ++r) {
    for (int f = 0; f < flips; ++f) {
      const int bit = rng.UniformInt(0, 8 * m.cols - 1);
      m.at<uchar>(r, bit / 8) ^= static_cast<uchar>(1u << (bit % 8));
    }
  }
  return m;
}

::testing::AssertionResult SameKnn(const Knn& got, const Knn& want) {
  if (got.size() != want.size()) {
    return ::testing::AssertionFailure() << "rows " << got.size() << " vs " << want.size();
  }
  for (size_t q = 0; q < got.size(); ++q) {
    if (got[q].size() != want[q].size()) {
      return ::testing::AssertionFailure() << "query " << q << ": " << got[q].size() << " vs "
                                           << want[q].size() << " neighbours";
    }
    for (size_t j = 0; j < got[q].size(); ++j) {
      const cv::DMatch& a = got[q][j];
      const cv::DMatch& b = want[q][j];
      if (a.queryIdx != b.queryIdx || a.trainIdx != b.trainIdx || a.distance != b.distance ||
          a.imgIdx != b.imgIdx) {
        return ::testing::AssertionFailure()
               << "query " << q << " neighbour " << j << ": got (" << a.queryIdx << ", "
               << a.trainIdx << ", " << a.distance << ") want (" << b.queryIdx << ", "
               << b.trainIdx << ", " << b.distance << ")";
      }
    }
  }
  return ::testing::AssertionSuccess();
}

// The SIMD kernels this CPU cannot run, e.g. "avx512": these tests do not
// exercise them here (a CPU that has them does).
std::string UnavailableKernelNames() {
  const std::vector<HammingKernel> have = AvailableHammingKernels();
  std::string missing;
  for (const HammingKernel k :
       {HammingKernel::kScalar, HammingKernel::kPopcnt, HammingKernel::kAvx2, HammingKernel::kAvx512}) {
    if (std::find(have.begin(), have.end(), k) != have.end()) continue;
    missing += std::string(missing.empty() ? "" : " ") + HammingKernelName(k);
  }
  return missing;
}

// Every kernel this CPU runs, each test compares them all with the naive
// reference. Records which were tested and which this CPU could not run (test
// properties "kernels_tested", "kernels_not_run" of the XML report) and says
// so on stdout once per process.
std::vector<HammingKernel> Kernels() {
  const std::vector<HammingKernel> k = AvailableHammingKernels();
  std::string tested;
  for (const HammingKernel x : k) tested += std::string(tested.empty() ? "" : " ") + HammingKernelName(x);
  const std::string missing = UnavailableKernelNames();
  ::testing::Test::RecordProperty("kernels_tested", tested);
  ::testing::Test::RecordProperty("kernels_not_run", missing.empty() ? "none" : missing);
  static const bool reported = [&] {
    std::cout << "[ info ] Hamming kernels tested: " << tested
              << "; not run (this CPU lacks them, cpu: " << CpuFeaturesString()
              << "): " << (missing.empty() ? "none" : missing) << "\n";
    return true;
  }();
  (void)reported;
  return k;
}

TEST(CpuFeatures, DetectionIsConsistent) {
  const CpuFeatures& f = GetCpuFeatures();
  EXPECT_FALSE(CpuFeaturesString().empty());
  if (f.avx512vpopcntdq) {
    EXPECT_TRUE(f.avx512f);
  }
  const std::vector<HammingKernel> k = Kernels();
  ASSERT_FALSE(k.empty());
  EXPECT_EQ(k.front(), HammingKernel::kScalar);
  std::cout << "[ info ] cpu: " << CpuFeaturesString() << "; kernels:";
  for (const HammingKernel x : k) std::cout << " " << HammingKernelName(x);
  std::cout << "; default " << HammingKernelName(DefaultHammingKernel()) << "\n";
  // A kernel this CPU lacks is refused, never run.
  const cv::Mat d = RandomBinary(4, 32, 1);
  Knn out;
  for (const HammingKernel x : {HammingKernel::kPopcnt, HammingKernel::kAvx2, HammingKernel::kAvx512}) {
    if (std::find(k.begin(), k.end(), x) != k.end()) continue;
    EXPECT_THROW(KnnMatchHamming(d, d, 1, 1, x, &out), std::invalid_argument) << HammingKernelName(x);
  }
}

TEST(HammingKernel, NamesRoundTrip) {
  for (const HammingKernel k : {HammingKernel::kAuto, HammingKernel::kScalar, HammingKernel::kPopcnt,
                                HammingKernel::kAvx2, HammingKernel::kAvx512}) {
    EXPECT_EQ(ParseHammingKernel(HammingKernelName(k)), k);
  }
  EXPECT_THROW(ParseHammingKernel("sse9"), std::invalid_argument);
}

// Every kernel, width, size, k and thread count against the naive reference.
TEST(KnnMatchHamming, EveryKernelMatchesNaiveOnRandomDescriptors) {
  const std::vector<int> widths = {1, 7, 8, 16, 31, 32, 33, 61, 64, 100};
  const std::vector<std::pair<int, int>> sizes = {{0, 5},  {5, 0},   {1, 1},   {1, 9},
                                                  {13, 7}, {17, 33}, {64, 100}, {3, 257}};
  uint64_t seed = 1;
  for (const int bytes : widths) {
    for (const auto& [nq, nt] : sizes) {
      const cv::Mat q = nq == 0 ? cv::Mat() : RandomBinary(nq, bytes, seed++);
      const cv::Mat t = nt == 0 ? cv::Mat() : RandomBinary(nt, bytes, seed++);
      for (const int k : {1, 2, 3, nt + 2}) {
        const Knn want = match_internal::NaiveKnnMatch(q, t, cv::NORM_HAMMING, k);
        for (const HammingKernel kernel : Kernels()) {
          for (const int threads : {1, 2, 3}) {
            Knn got;
            KnnMatchHamming(q, t, k, threads, kernel, &got);
            ASSERT_TRUE(SameKnn(got, want))
                << HammingKernelName(kernel) << " bytes=" << bytes << " " << nq << "x" << nt
                << " k=" << k << " threads=" << threads;
            ASSERT_EQ(got.size(), static_cast<size_t>(nq));
          }
        }
      }
    }
  }
}

// Descriptors drawn from a handful of distinct rows: nearly every candidate
// ties, so only the (distance, index) rule decides the neighbours.
TEST(KnnMatchHamming, TiesAreBrokenBySmallerTrainIndex) {
  for (const int bytes : {32, 64, 20}) {
    for (const int distinct : {1, 2, 5}) {
      const cv::Mat q = FromSmallSet(45, bytes, distinct, 7 + distinct);
      const cv::Mat t = FromSmallSet(203, bytes, distinct, 7 + distinct);  // same pool
      for (const int k : {1, 2, 4}) {
        const Knn want = match_internal::NaiveKnnMatch(q, t, cv::NORM_HAMMING, k);
        for (const HammingKernel kernel : Kernels()) {
          for (const int threads : {1, 2}) {
            Knn got;
            KnnMatchHamming(q, t, k, threads, kernel, &got);
            ASSERT_TRUE(SameKnn(got, want)) << HammingKernelName(kernel) << " bytes=" << bytes
                                            << " distinct=" << distinct << " k=" << k;
          }
        }
        // The rule itself: equal distances come in increasing train index.
        for (const auto& nn : want) {
          for (size_t j = 1; j < nn.size(); ++j) {
            ASSERT_LE(nn[j - 1].distance, nn[j].distance);
            if (nn[j - 1].distance == nn[j].distance) {
              ASSERT_LT(nn[j - 1].trainIdx, nn[j].trainIdx);
            }
          }
        }
      }
    }
  }
}

TEST(KnnMatchHamming, LargerSetsWithNearDuplicatesMatchNaive) {
  for (const int bytes : {32, 64}) {
    const cv::Mat t = RandomBinary(1001, bytes, 99 + bytes);
    cv::Mat q = FlipBits(t.rowRange(100, 403), 3, 5);  // close to train rows, some exact
    cv::vconcat(q, t.rowRange(0, 20), q);
    const Knn want = match_internal::NaiveKnnMatch(q, t, cv::NORM_HAMMING, 2);
    for (const HammingKernel kernel : Kernels()) {
      for (const int threads : {1, 2, 0}) {
        Knn got;
        KnnMatchHamming(q, t, 2, threads, kernel, &got);
        ASSERT_TRUE(SameKnn(got, want)) << HammingKernelName(kernel) << " bytes=" << bytes;
      }
    }
  }
}

// A train set over 1 MiB packed is shared by the threads, a smaller one
// copied per thread: both paths against the naive reference.
TEST(KnnMatchHamming, TrainSetsAboveAndBelowTheCopyLimitMatchNaive) {
  for (const int rows : {3000, 40000}) {
    const cv::Mat t = RandomBinary(rows, 32, 7 + rows);
    cv::Mat q = FlipBits(t.rowRange(10, 90), 2, 11);
    const Knn want = match_internal::NaiveKnnMatch(q, t, cv::NORM_HAMMING, 2);
    for (const int threads : {1, 2, 3}) {
      Knn got;
      KnnMatchHamming(q, t, 2, threads, HammingKernel::kAuto, &got);
      ASSERT_TRUE(SameKnn(got, want)) << rows << " rows, " << threads << " threads";
    }
  }
}

TEST(KnnMatchHamming, ExtremeDistancesAndWideRows) {
  for (const int bytes : {32, 64, 4096}) {
    cv::Mat t(3, bytes, CV_8UC1, cv::Scalar(0));
    t.row(1).setTo(255);
    t.row(2).setTo(0x0f);
    cv::Mat q(2, bytes, CV_8UC1, cv::Scalar(255));
    q.row(1).setTo(0);
    const Knn want = match_internal::NaiveKnnMatch(q, t, cv::NORM_HAMMING, 3);
    ASSERT_EQ(want[0][2].distance, 8.f * bytes);
    for (const HammingKernel kernel : Kernels()) {
      Knn got;
      KnnMatchHamming(q, t, 3, 1, kernel, &got);
      EXPECT_TRUE(SameKnn(got, want)) << HammingKernelName(kernel) << " bytes=" << bytes;
      KnnMatchHamming(q, t, 2, 1, kernel, &got);
      ASSERT_EQ(got[1].size(), 2u);
      EXPECT_EQ(got[1][0].trainIdx, 0);
      EXPECT_EQ(got[1][1].trainIdx, 2);
      EXPECT_EQ(got[1][1].distance, 4.f * bytes);
    }
  }
}

TEST(KnnMatchHamming, IdenticalToOpenCvBfMatcher) {
  cv::setNumThreads(1);
  for (const int bytes : {32, 64}) {
    const std::vector<std::pair<cv::Mat, cv::Mat>> sets = {
        {RandomBinary(257, bytes, 3), RandomBinary(511, bytes, 4)},
        {FromSmallSet(100, bytes, 4, 5), FromSmallSet(300, bytes, 4, 5)}};
    for (const auto& [q, t] : sets) {
      Knn want;
      cv::BFMatcher(cv::NORM_HAMMING).knnMatch(q, t, want, 2);
      for (const HammingKernel kernel : Kernels()) {
        Knn got;
        KnnMatchHamming(q, t, 2, 2, kernel, &got);
        EXPECT_TRUE(SameKnn(got, want)) << HammingKernelName(kernel) << " bytes=" << bytes;
      }
    }
  }
}

TEST(KnnMatch, OutputVectorIsReused) {
  const cv::Mat q = RandomBinary(10, 32, 1), t = RandomBinary(20, 32, 2);
  Knn out(50, std::vector<cv::DMatch>(7));
  KnnMatch(q, t, cv::NORM_HAMMING, 2, 1, &out);
  EXPECT_TRUE(SameKnn(out, match_internal::NaiveKnnMatch(q, t, cv::NORM_HAMMING, 2)));
  KnnMatch(q, cv::Mat(), cv::NORM_HAMMING, 2, 1, &out);
  ASSERT_EQ(out.size(), 10u);
  for (const auto& v : out) EXPECT_TRUE(v.empty());
  KnnMatch(cv::Mat(), t, cv::NORM_HAMMING, 2, 1, &out);
  EXPECT_TRUE(out.empty());
}

TEST(KnnMatch, RowRangeOfAContinuousMatrixIsAccepted) {
  const cv::Mat big = RandomBinary(50, 32, 8);
  const cv::Mat q = big.rowRange(5, 17), t = big.rowRange(20, 50);
  Knn got;
  KnnMatch(q, t, cv::NORM_HAMMING, 2, 1, &got);
  EXPECT_TRUE(SameKnn(got, match_internal::NaiveKnnMatch(q.clone(), t.clone(), cv::NORM_HAMMING, 2)));
}

cv::Mat RandomFloat(int rows, int cols, uint64_t seed) {
  cv::Mat m(rows, cols, CV_32FC1);
  Rng rng(seed);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) m.at<float>(r, c) = static_cast<float>(rng.Uniform(-1, 1));
  }
  return m;
}

TEST(KnnMatchL2, MatchesNaiveReference) {
  for (const int dims : {1, 3, 8, 13, 64, 128}) {
    for (const auto& [nq, nt] : std::vector<std::pair<int, int>>{{1, 1}, {7, 30}, {40, 91}}) {
      const cv::Mat q = RandomFloat(nq, dims, 11 + dims), t = RandomFloat(nt, dims, 12 + dims);
      for (const int k : {1, 2, 5}) {
        const Knn want = match_internal::NaiveKnnMatch(q, t, cv::NORM_L2, k);
        for (const int threads : {1, 2}) {
          Knn got;
          KnnMatch(q, t, cv::NORM_L2, k, threads, &got);
          ASSERT_EQ(got.size(), want.size());
          for (size_t i = 0; i < got.size(); ++i) {
            ASSERT_EQ(got[i].size(), want[i].size());
            for (size_t j = 0; j < got[i].size(); ++j) {
              // Random floats: no near-ties, so the same neighbours; float vs double sums.
              EXPECT_EQ(got[i][j].trainIdx, want[i][j].trainIdx) << "dims=" << dims;
              EXPECT_NEAR(got[i][j].distance, want[i][j].distance, 1e-5 * (1 + want[i][j].distance));
              EXPECT_EQ(got[i][j].queryIdx, static_cast<int>(i));
            }
          }
        }
      }
    }
  }
}

TEST(KnnMatchL2, ExactTiesUseSmallerIndex) {
  cv::Mat t = (cv::Mat_<float>(4, 2) << 1, 0, 0, 1, -1, 0, 0, -1);
  cv::Mat q = (cv::Mat_<float>(1, 2) << 0, 0);
  Knn got;
  KnnMatch(q, t, cv::NORM_L2, 4, 1, &got);
  ASSERT_EQ(got[0].size(), 4u);
  for (int j = 0; j < 4; ++j) {
    EXPECT_EQ(got[0][j].trainIdx, j);
    EXPECT_FLOAT_EQ(got[0][j].distance, 1.f);
  }
}

// Hand-made 1-byte descriptors: distances are popcounts of XORs.
cv::Mat Bytes(const std::vector<int>& v) {
  cv::Mat m(static_cast<int>(v.size()), 1, CV_8UC1);
  for (size_t i = 0; i < v.size(); ++i) m.at<uchar>(static_cast<int>(i), 0) = static_cast<uchar>(v[i]);
  return m;
}

TEST(Match, RatioTestKeepsOnlyDistinctiveMatches) {
  // query 0 = 0x00: train 0x01 (d 1), 0x07 (d 3) -> 1 < 0.5*3 kept.
  // query 1 = 0xF0: train 0xF1 (d 1) and 0xF2 (d 1) tie -> dropped.
  const cv::Mat train = Bytes({0x01, 0x07, 0xF1, 0xF2});
  const cv::Mat query = Bytes({0x00, 0xF0});
  MatchOptions o;
  o.ratio = 0.5f;
  std::vector<cv::DMatch> m = Match(query, train, cv::NORM_HAMMING, o);
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0].queryIdx, 0);
  EXPECT_EQ(m[0].trainIdx, 0);
  EXPECT_EQ(m[0].distance, 1.f);
  // Strict inequality: 1 < 0.3333*3 is false.
  o.ratio = 1.f / 3.f;
  EXPECT_TRUE(Match(Bytes({0x00}), Bytes({0x01, 0x07}), cv::NORM_HAMMING, o).empty());
  // Off: both queries matched, ties to the smaller index.
  o.ratio = 0.f;
  m = Match(query, train, cv::NORM_HAMMING, o);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[1].trainIdx, 2);
  // A single train row has no competitor and passes.
  o.ratio = 0.5f;
  EXPECT_EQ(Match(query, Bytes({0x01}), cv::NORM_HAMMING, o).size(), 2u);
}

TEST(Match, MutualCheckIsOneToOne) {
  // Both queries' nearest is train 0; train 0's nearest is query 1.
  const cv::Mat train = Bytes({0x0F, 0xFF});
  const cv::Mat query = Bytes({0x00, 0x07});  // d(q0,t0)=4, d(q0,t1)=8, d(q1,t0)=1
  MatchOptions o;
  std::vector<cv::DMatch> m = Match(query, train, cv::NORM_HAMMING, o);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0].trainIdx, 0);
  EXPECT_EQ(m[1].trainIdx, 0);
  o.mutual = true;
  m = Match(query, train, cv::NORM_HAMMING, o);
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0].queryIdx, 1);
  EXPECT_EQ(m[0].trainIdx, 0);
  // Random sets: every mutual match is the best both ways, and no train row is reused.
  const cv::Mat q = RandomBinary(300, 32, 21), t = FlipBits(q.rowRange(0, 200), 40, 22);
  o.threads = 2;
  m = Match(q, t, cv::NORM_HAMMING, o);
  const Knn fwd = match_internal::NaiveKnnMatch(q, t, cv::NORM_HAMMING, 1);
  const Knn back = match_internal::NaiveKnnMatch(t, q, cv::NORM_HAMMING, 1);
  std::vector<int> used(200, 0);
  size_t expected = 0;
  for (int i = 0; i < q.rows; ++i) {
    if (back[static_cast<size_t>(fwd[static_cast<size_t>(i)][0].trainIdx)][0].trainIdx == i) ++expected;
  }
  EXPECT_EQ(m.size(), expected);
  for (size_t i = 0; i < m.size(); ++i) {
    EXPECT_EQ(++used[static_cast<size_t>(m[i].trainIdx)], 1);
    if (i > 0) {
      EXPECT_LT(m[i - 1].queryIdx, m[i].queryIdx);
    }
  }
}

TEST(Match, RadiusDropsFarMatchesInclusive) {
  const cv::Mat train = Bytes({0x00});
  const cv::Mat query = Bytes({0x01, 0x03, 0x07});  // d = 1, 2, 3
  MatchOptions o;
  o.max_distance = 2;
  const std::vector<cv::DMatch> m = Match(query, train, cv::NORM_HAMMING, o);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0].queryIdx, 0);
  EXPECT_EQ(m[1].queryIdx, 1);
  o.max_distance = 0;
  EXPECT_TRUE(Match(query, train, cv::NORM_HAMMING, o).empty());
}

TEST(Match, L2WithRatio) {
  const cv::Mat train = (cv::Mat_<float>(3, 2) << 0, 0, 10, 0, 0.5f, 0);
  const cv::Mat query = (cv::Mat_<float>(2, 2) << 9.9f, 0, 0.25f, 0);
  MatchOptions o;
  o.ratio = 0.8f;
  const std::vector<cv::DMatch> m = Match(query, train, cv::NORM_L2, o);
  ASSERT_EQ(m.size(), 1u);  // query 1 is equidistant to train 0 and 2
  EXPECT_EQ(m[0].queryIdx, 0);
  EXPECT_EQ(m[0].trainIdx, 1);
  EXPECT_NEAR(m[0].distance, 0.1f, 1e-5);
}

void ExpectInvalid(const std::function<void()>& fn, const std::vector<std::string>& words) {
  try {
    fn();
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    for (const std::string& w : words) {
      EXPECT_NE(msg.find(w), std::string::npos) << "'" << w << "' not in: " << msg;
    }
  }
}

TEST(KnnMatch, BadInputsThrowNamingTheArgument) {
  Knn out;
  const cv::Mat a = RandomBinary(4, 32, 1), b = RandomBinary(4, 64, 2);
  ExpectInvalid([&] { KnnMatch(a, b, cv::NORM_HAMMING, 2, 1, &out); }, {"train", "32 columns", "64"});
  ExpectInvalid([&] { KnnMatch(a, RandomFloat(4, 32, 3), cv::NORM_HAMMING, 2, 1, &out); },
                {"train", "CV_8UC1", "CV_32FC1"});
  ExpectInvalid([&] { KnnMatch(a, a, cv::NORM_L2, 2, 1, &out); }, {"query", "CV_32FC1", "CV_8UC1"});
  ExpectInvalid([&] { KnnMatch(a, a, cv::NORM_L1, 2, 1, &out); }, {"norm", "NORM_HAMMING"});
  ExpectInvalid([&] { KnnMatch(a, a, cv::NORM_HAMMING, 0, 1, &out); }, {"k", ">= 1", "0"});
  ExpectInvalid([&] { KnnMatch(a, a, cv::NORM_HAMMING, 1, -1, &out); }, {"threads", "-1"});
  ExpectInvalid([&] { KnnMatch(a, a, cv::NORM_HAMMING, 1, 1, nullptr); }, {"out"});
  const cv::Mat wide = RandomBinary(4, 40, 4);
  ExpectInvalid([&] { KnnMatch(wide.colRange(0, 32), a, cv::NORM_HAMMING, 1, 1, &out); },
                {"query", "continuous"});
  const cv::Mat c3(4, 32, CV_8UC3, cv::Scalar(1, 2, 3));
  ExpectInvalid([&] { KnnMatch(c3, c3, cv::NORM_HAMMING, 1, 1, &out); }, {"query", "CV_8UC1", "CV_8UC3"});
  const cv::Mat too_wide(1, kMaxHammingBytes + 1, CV_8UC1, cv::Scalar(0));
  ExpectInvalid([&] { KnnMatch(too_wide, too_wide, cv::NORM_HAMMING, 1, 1, &out); },
                {"query", "4096", "4097"});
  // Too many rows, without allocating them: a header over one shared row.
  const cv::Mat one(1, 1, CV_8UC1, cv::Scalar(0));
  const cv::Mat tall(kMaxDescriptorRows + 1, 1, CV_8UC1, one.data);  // never read
  ExpectInvalid([&] { KnnMatch(a.col(0).clone(), tall, cv::NORM_HAMMING, 1, 1, &out); }, {"train"});
  ExpectInvalid([&] { KnnMatchHamming(a, a, 1, 1, static_cast<HammingKernel>(99), &out); }, {"kernel"});
  const int dims3[] = {2, 2, 2};
  const cv::Mat cube(3, dims3, CV_8UC1, cv::Scalar(0));
  ExpectInvalid([&] { KnnMatch(cube, a, cv::NORM_HAMMING, 1, 1, &out); }, {"query", "2-D"});
}

TEST(Match, BadOptionsThrow) {
  const cv::Mat a = RandomBinary(4, 32, 1);
  MatchOptions o;
  o.ratio = 1.5f;
  ExpectInvalid([&] { Match(a, a, cv::NORM_HAMMING, o); }, {"options.ratio", "1.5"});
  o.ratio = -0.1f;
  ExpectInvalid([&] { Match(a, a, cv::NORM_HAMMING, o); }, {"options.ratio"});
  o.ratio = 0;
  o.threads = -2;
  ExpectInvalid([&] { Match(a, a, cv::NORM_HAMMING, o); }, {"options.threads"});
  o.threads = 1;
  o.max_distance = std::nanf("");
  ExpectInvalid([&] { Match(a, a, cv::NORM_HAMMING, o); }, {"options.max_distance"});
}

}  // namespace
}  // namespace lowvis
