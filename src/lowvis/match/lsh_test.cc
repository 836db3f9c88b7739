// HammingLsh: recall against brute force on planted neighbours, consistency
// of its distances, and input checks.
#include "lowvis/match/lsh.h"

#include <set>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "lowvis/core/rng.h"
#include "lowvis/match/matcher.h"
#include "lowvis/match/testing/random_descriptors.h"

namespace lowvis {
namespace {

using Knn = std::vector<std::vector<cv::DMatch>>;

using test_util::RandomBinary;

// Each query row is a train row with `flips` distinct random bits flipped.
cv::Mat Planted(const cv::Mat& train, int count, int flips, uint64_t seed) {
  Rng rng(seed);
  cv::Mat q(count, train.cols, CV_8UC1);
  for (int i = 0; i < count; ++i) {
    train.row(rng.UniformInt(0, train.rows - 1)).copyTo(q.row(i));
    std::set<int> bits;
    while (static_cast<int>(bits.size()) < flips) bits.insert(rng.UniformInt(0, 8 * train.cols - 1));
    for (const int b : bits) q.at<uchar>(i, b / 8) ^= static_cast<uchar>(1u << (b % 8));
  }
  return q;
}

// Fraction of queries whose exact nearest neighbour (by brute force, same
// tie rule) is the LSH's first result.
double Recall1(const Knn& lsh, const Knn& exact) {
  int hit = 0;
  for (size_t i = 0; i < exact.size(); ++i) {
    if (!lsh[i].empty() && lsh[i][0].trainIdx == exact[i][0].trainIdx &&
        lsh[i][0].distance == exact[i][0].distance) {
      ++hit;
    }
  }
  return exact.empty() ? 0 : static_cast<double>(hit) / static_cast<double>(exact.size());
}

TEST(HammingLsh, RecallOfPlantedNeighboursAboveMinimum) {
  const cv::Mat train = RandomBinary(20000, 32, 1);
  const cv::Mat query = Planted(train, 500, 16, 2);  // 16 of 256 bits flipped
  Knn exact;
  KnnMatch(query, train, cv::NORM_HAMMING, 2, 0, &exact);
  HammingLsh lsh;  // defaults: 8 tables, 16 bits, radius 1
  lsh.Build(train);
  Knn got;
  LshQueryStats stats;
  lsh.Knn(query, 2, 2, &got, &stats);
  const double recall = Recall1(got, exact);
  std::cout << "[ info ] recall@1 " << recall << ", candidates/query "
            << static_cast<double>(stats.candidates) / query.rows << " of " << train.rows << "\n";
  // Theory: 1 - (1 - 0.736)^8 > 0.9999 per query; allow slack for the sample.
  EXPECT_GE(recall, 0.97);
  EXPECT_LT(stats.candidates, static_cast<int64_t>(query.rows) * train.rows / 10);  // sub-linear
  EXPECT_EQ(stats.probes, static_cast<int64_t>(query.rows) * 8 * 17);

  // Radius 0 is cheaper and recalls less; radius 2 recalls at least as much.
  HammingLshOptions o;
  o.probe_radius = 0;
  HammingLsh lsh0(o);
  lsh0.Build(train);
  Knn got0;
  lsh0.Knn(query, 1, 1, &got0);
  const double recall0 = Recall1(got0, exact);
  EXPECT_LT(recall0, recall);
  EXPECT_GE(recall0, 0.8);  // theory: 1 - (1 - 0.356)^8 = 0.97
  o.probe_radius = 2;
  HammingLsh lsh2(o);
  lsh2.Build(train);
  Knn got2;
  lsh2.Knn(query, 1, 1, &got2);
  EXPECT_GE(Recall1(got2, exact), recall);
}

TEST(HammingLsh, ResultsAreExactDistancesSortedAndThreadIndependent) {
  const cv::Mat train = RandomBinary(3000, 64, 3);
  const cv::Mat query = Planted(train, 200, 40, 4);
  HammingLshOptions o;
  o.key_bits = 12;
  HammingLsh lsh(o);
  lsh.Build(train);
  Knn a, b;
  lsh.Knn(query, 5, 1, &a);
  lsh.Knn(query, 5, 3, &b);
  ASSERT_EQ(a.size(), 200u);
  Knn exact;
  KnnMatch(query, train, cv::NORM_HAMMING, 3000, 1, &exact);
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].size(), b[i].size());
    ASSERT_LE(a[i].size(), 5u);
    std::vector<float> d(3000);
    for (const cv::DMatch& m : exact[i]) d[static_cast<size_t>(m.trainIdx)] = m.distance;
    for (size_t j = 0; j < a[i].size(); ++j) {
      EXPECT_EQ(a[i][j].trainIdx, b[i][j].trainIdx);
      EXPECT_EQ(a[i][j].queryIdx, static_cast<int>(i));
      EXPECT_EQ(a[i][j].distance, d[static_cast<size_t>(a[i][j].trainIdx)]);
      if (j > 0) {
        EXPECT_TRUE(a[i][j - 1].distance < a[i][j].distance ||
                    (a[i][j - 1].distance == a[i][j].distance &&
                     a[i][j - 1].trainIdx < a[i][j].trainIdx));
      }
    }
  }
}

TEST(HammingLsh, IdenticalRowsAreFoundAndEmptyInputsGiveEmptyResults) {
  const cv::Mat train = RandomBinary(100, 16, 5);
  HammingLsh lsh;
  lsh.Build(train);
  Knn out;
  lsh.Knn(train, 1, 1, &out);
  for (int i = 0; i < 100; ++i) {
    ASSERT_EQ(out[static_cast<size_t>(i)].size(), 1u);
    EXPECT_EQ(out[static_cast<size_t>(i)][0].trainIdx, i);
    EXPECT_EQ(out[static_cast<size_t>(i)][0].distance, 0.f);
  }
  lsh.Knn(cv::Mat(), 1, 1, &out);
  EXPECT_TRUE(out.empty());
  HammingLsh empty;
  empty.Build(cv::Mat());
  empty.Knn(train, 2, 1, &out);
  ASSERT_EQ(out.size(), 100u);
  for (const auto& v : out) EXPECT_TRUE(v.empty());
}

TEST(HammingLsh, BadOptionsAndInputsThrow) {
  const cv::Mat train = RandomBinary(10, 1, 6);
  HammingLshOptions o;
  o.key_bits = 16;  // > 8 bits of a 1-byte descriptor
  EXPECT_THROW(HammingLsh(o).Build(train), std::invalid_argument);
  o = {};
  o.tables = 0;
  EXPECT_THROW(HammingLsh(o).Build(train), std::invalid_argument);
  o = {};
  o.key_bits = 21;
  EXPECT_THROW(HammingLsh(o).Build(RandomBinary(10, 32, 7)), std::invalid_argument);
  o = {};
  o.probe_radius = 3;
  EXPECT_THROW(HammingLsh(o).Build(RandomBinary(10, 32, 7)), std::invalid_argument);
  HammingLsh lsh;
  EXPECT_THROW(lsh.Build(cv::Mat(3, 32, CV_32FC1, cv::Scalar(0))), std::invalid_argument);
  lsh.Build(RandomBinary(10, 32, 8));
  Knn out;
  EXPECT_THROW(lsh.Knn(RandomBinary(2, 64, 9), 1, 1, &out), std::invalid_argument);
  EXPECT_THROW(lsh.Knn(RandomBinary(2, 32, 9), 0, 1, &out), std::invalid_argument);
  EXPECT_THROW(lsh.Knn(RandomBinary(2, 32, 9), 1, -1, &out), std::invalid_argument);
}

}  // namespace
}  // namespace lowvis
