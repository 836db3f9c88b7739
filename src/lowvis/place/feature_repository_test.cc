#include "lowvis/place/feature_repository.h"

#include <gtest/gtest.h>

#include "lowvis/core/rng.h"
#include "lowvis/match/testing/random_descriptors.h"

namespace lowvis {
namespace {

// Balanced random descriptors (about half the bits set, never near-empty).
cv::Mat Random(int n, Rng& rng) { return test_util::RandomBinary(n, 32, rng); }

// `d` with `flips` distinct low bits of each byte 0..flips-1 flipped.
cv::Mat Flip(const cv::Mat& d, int flips) {
  cv::Mat m = d.clone();
  for (int r = 0; r < m.rows; ++r) {
    for (int f = 0; f < flips; ++f) m.at<uint8_t>(r, f % 32) ^= static_cast<uint8_t>(1u << (f / 32));
  }
  return m;
}

FeatureRepositoryOptions Exactish() {
  FeatureRepositoryOptions o;
  o.tables = 16;
  o.key_bits = 12;
  o.probe_radius = 1;
  o.min_votes = 3;
  return o;
}

TEST(FeatureRepository, VotesOnAHandBuiltCase) {
  Rng rng(5);
  const cv::Mat a = Random(10, rng), b = Random(10, rng), c = Random(10, rng);
  FeatureRepository repo(Exactish());
  // Place 0 sees a; place 1 sees b and the first 5 features of a again
  // (merged into a's entries); place 2 sees c.
  EXPECT_EQ(repo.Insert(0, a).added, 10);
  cv::Mat p1;
  cv::vconcat(b, Flip(a.rowRange(0, 5), 2), p1);
  const RepositoryUpdate u1 = repo.Insert(1, p1);
  EXPECT_EQ(u1.added, 10);
  EXPECT_EQ(u1.matched, 5);
  EXPECT_EQ(repo.Insert(2, c).added, 10);
  EXPECT_EQ(repo.size(), 30u);
  // a's first five entries link places 0 and 1 (merge on insert).
  EXPECT_EQ(repo.Links(0), (std::vector<uint32_t>{0, 1}));
  EXPECT_EQ(repo.Links(5), (std::vector<uint32_t>{0}));

  // A query with 8 features of a (slightly changed) and 4 of c: place 0 gets
  // 8 votes, place 1 gets 5 (the shared entries), place 2 gets 4.
  cv::Mat q;
  cv::vconcat(Flip(a.rowRange(0, 8), 5), Flip(c.rowRange(0, 4), 5), q);
  const std::vector<PlaceVote> votes = repo.Query(q);
  ASSERT_EQ(votes.size(), 3u);
  EXPECT_EQ(votes[0].place, 0u);
  EXPECT_EQ(votes[0].votes, 8);
  EXPECT_EQ(votes[1].place, 1u);
  EXPECT_EQ(votes[1].votes, 5);
  EXPECT_EQ(votes[2].place, 2u);
  EXPECT_EQ(votes[2].votes, 4);
  EXPECT_EQ(repo.Votes(q, 4), (std::vector<int>{8, 5, 4, 0}));
  // min_votes: with 3 features of c only, place 2 has 3 votes (kept), and
  // with 2 it is dropped.
  EXPECT_EQ(repo.Query(c.rowRange(0, 3)).size(), 1u);
  EXPECT_TRUE(repo.Query(c.rowRange(0, 2)).empty());
  EXPECT_EQ(repo.Query(q, 1).size(), 1u);
}

TEST(FeatureRepository, DistanceLimitAndNearEmptyDescriptors) {
  Rng rng(6);
  const cv::Mat a = Random(20, rng);
  FeatureRepositoryOptions o = Exactish();
  o.min_votes = 1;
  o.max_distance = 10;
  FeatureRepository repo(o);
  repo.Insert(0, a);
  // 9 flipped bits match (< 10), 10 do not: both are LSH candidates (16
  // tables, one probe bit), the distance limit decides.
  EXPECT_EQ(repo.Votes(Flip(a, 9), 1)[0], 20);
  EXPECT_EQ(repo.Votes(Flip(a, 10), 1)[0], 0);
  // All-zero rows are skipped on insert and do not vote.
  const cv::Mat zeros = cv::Mat::zeros(3, 32, CV_8UC1);
  const RepositoryUpdate u = repo.Insert(1, zeros);
  EXPECT_EQ(u.skipped, 3);
  EXPECT_EQ(u.added, 0);
  EXPECT_EQ(repo.size(), 20u);
}

TEST(FeatureRepository, DescriptorsOfOneImageDoNotMergeWithEachOther) {
  Rng rng(7);
  const cv::Mat a = Random(1, rng);
  cv::Mat twice;
  cv::vconcat(a, a, twice);
  FeatureRepository repo(Exactish());
  EXPECT_EQ(repo.Insert(0, twice).added, 2);
  const RepositoryUpdate u = repo.Insert(1, a);
  EXPECT_EQ(u.matched, 1);
  EXPECT_EQ(repo.Links(0), (std::vector<uint32_t>{0, 1}));  // the older entry wins the tie
  EXPECT_EQ(repo.Links(1), (std::vector<uint32_t>{0}));
}

TEST(FeatureRepository, QueryAndInsertRanksBeforeInserting) {
  Rng rng(8);
  const cv::Mat a = Random(12, rng);
  FeatureRepository repo(Exactish());
  EXPECT_TRUE(repo.QueryAndInsert(0, a, -1).empty());
  const std::vector<PlaceVote> v = repo.QueryAndInsert(1, Flip(a, 3), -1);
  ASSERT_EQ(v.size(), 1u);
  EXPECT_EQ(v[0].place, 0u);
  EXPECT_EQ(v[0].votes, 12);
  EXPECT_EQ(repo.size(), 12u);  // all merged
}

TEST(FeatureRepository, EmptyAndBadInput) {
  FeatureRepository repo;
  EXPECT_TRUE(repo.Query(cv::Mat()).empty());
  EXPECT_EQ(repo.Insert(0, cv::Mat()).added, 0);
  EXPECT_EQ(repo.Votes(cv::Mat(), 3), (std::vector<int>{0, 0, 0}));
  Rng rng(9);
  repo.Insert(0, Random(5, rng));
  EXPECT_THROW(repo.Query(cv::Mat::ones(2, 64, CV_8UC1)), std::invalid_argument);
  EXPECT_THROW(repo.Insert(1, cv::Mat::ones(2, 32, CV_32F)), std::invalid_argument);
  EXPECT_THROW(repo.Links(99), std::invalid_argument);
  FeatureRepositoryOptions bad;
  bad.tables = 0;
  EXPECT_THROW(FeatureRepository{bad}, std::invalid_argument);
  FeatureRepositoryOptions wide;
  wide.key_bits = 32;
  FeatureRepository narrow(wide);
  EXPECT_THROW(narrow.Insert(0, cv::Mat::ones(1, 2, CV_8UC1) * 255), std::invalid_argument);  // 16 bits < 32
}

}  // namespace
}  // namespace lowvis
