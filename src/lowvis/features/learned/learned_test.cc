#include <cmath>
#include <filesystem>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "lowvis/core/error.h"
#include "lowvis/core/rng.h"
#include "lowvis/features/learned/box_descriptor.h"
#include "lowvis/features/learned/hashsift.h"
#include "lowvis/features/learned/learned_descriptor.h"
#include "lowvis/features/learned/learned_reference.h"
#include "lowvis/features/learned/learned_tables.h"

namespace lowvis {
namespace {

BoxTable RandomBoxTable(int bits, uint64_t seed, const std::string& kind = "bad") {
  Rng rng(seed);
  BoxTable t;
  t.name = kind + "-" + std::to_string(bits);
  t.kind = kind;
  t.bits = bits;
  while (static_cast<int>(t.features.size()) < bits) {
    BoxFeature f;
    f.r = rng.UniformInt(1, 7);
    f.x1 = rng.UniformInt(f.r, 31 - f.r);
    f.y1 = rng.UniformInt(f.r, 31 - f.r);
    f.x2 = rng.UniformInt(f.r, 31 - f.r);
    f.y2 = rng.UniformInt(f.r, 31 - f.r);
    f.threshold = static_cast<float>(rng.UniformInt(-300, 300)) / 10.0f + 0.05f;
    t.features.push_back(f);
  }
  return t;
}

HashSiftTable RandomHashSiftTable(int bits, uint64_t seed) {
  Rng rng(seed);
  HashSiftTable t;
  t.name = "hashsift-" + std::to_string(bits);
  t.bits = bits;
  t.sigma = 0.7f;
  for (int k = 0; k < bits * 129; ++k) {
    t.weights.push_back(static_cast<float>(k % 129 == 0 ? rng.Normal(0, 300) : rng.Normal(0, 1)));
  }
  return t;
}

cv::Mat TestImage(int w, int h, uint64_t seed) {
  cv::Mat noise(h, w, CV_8U);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
  cv::Mat smooth;
  cv::GaussianBlur(noise, smooth, cv::Size(0, 0), 1.5);
  cv::normalize(smooth, smooth, 0, 255, cv::NORM_MINMAX);
  return smooth;
}

std::vector<cv::KeyPoint> RandomKeypoints(cv::Size size, int n, uint64_t seed) {
  Rng rng(seed);
  std::vector<cv::KeyPoint> kps;
  for (int i = 0; i < n; ++i) {
    const float x = static_cast<float>(rng.Uniform(-10, size.width + 10));
    const float y = static_cast<float>(rng.Uniform(-10, size.height + 10));
    const float s = static_cast<float>(rng.Uniform(5, 120));
    const float a = i % 5 == 0 ? -1.0f : static_cast<float>(rng.Uniform(0, 360));
    kps.emplace_back(x, y, i % 17 == 0 ? 0.0f : s, a);
  }
  // Well inside too, so that the fast path is exercised.
  for (int i = 0; i < n; ++i) {
    kps.emplace_back(static_cast<float>(rng.Uniform(60, size.width - 60)),
                     static_cast<float>(rng.Uniform(60, size.height - 60)),
                     static_cast<float>(rng.Uniform(20, 50)), static_cast<float>(rng.Uniform(0, 360)));
  }
  return kps;
}

int DiffBits(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size()) return -1;
  int d = 0;
  for (int i = 0; i < a.rows; ++i) d += static_cast<int>(cv::norm(a.row(i), b.row(i), cv::NORM_HAMMING));
  return d;
}

TEST(BoxDescriptor, MatchesNaiveReferenceBitForBit) {
  const cv::Mat img = TestImage(240, 180, 1);
  const auto kps = RandomKeypoints(img.size(), 300, 2);
  for (int bits : {256, 512}) {
    const BoxTable table = RandomBoxTable(bits, 3 + bits);
    for (double scale : {1.0, 5.0}) {
      cv::Mat fast;
      ComputeBoxDescriptors(img, kps, table, scale, 1, &fast);
      const cv::Mat ref = reference::BoxDescriptors(img, kps, table, scale);
      ASSERT_EQ(fast.rows, static_cast<int>(kps.size()));
      ASSERT_EQ(fast.cols, bits / 8);
      EXPECT_EQ(DiffBits(fast, ref), 0) << bits << " bits, scale " << scale;
      // Several threads: the banded integral and the split keypoints.
      for (const int threads : {2, 3, 7}) {
        cv::Mat par;
        ComputeBoxDescriptors(img, kps, table, scale, threads, &par);
        EXPECT_EQ(DiffBits(fast, par), 0) << threads << " threads";
      }
    }
  }
}

// Most keypoints on one row: the bands between them are empty, and the
// banded integral must still equal the serial one.
TEST(BoxDescriptor, ThreadsWithEmptyBandsMatchOneThread) {
  const cv::Mat img = TestImage(300, 200, 5);
  std::vector<cv::KeyPoint> kps;
  for (int i = 0; i < 400; ++i) kps.emplace_back(20.0f + 0.6f * static_cast<float>(i), 90.5f, 31.0f, 7.0f * i);
  for (int i = 0; i < 40; ++i) kps.emplace_back(150.0f, 5.0f + 4.8f * static_cast<float>(i), 20.0f, 3.0f * i);
  const BoxTable table = RandomBoxTable(256, 11);
  cv::Mat one;
  ComputeBoxDescriptors(img, kps, table, 1.0, 1, &one);
  EXPECT_EQ(DiffBits(one, reference::BoxDescriptors(img, kps, table, 1.0)), 0);
  for (const int threads : {2, 4, 6}) {
    cv::Mat par;
    ComputeBoxDescriptors(img, kps, table, 1.0, threads, &par);
    EXPECT_EQ(DiffBits(one, par), 0) << threads << " threads";
  }
}

TEST(BoxDescriptor, TinyImagesAndOutsideKeypointsAreSafe) {
  const BoxTable table = RandomBoxTable(256, 11);
  for (cv::Size size : {cv::Size(1, 1), cv::Size(5, 3), cv::Size(31, 2), cv::Size(33, 33)}) {
    const cv::Mat img = TestImage(size.width, size.height, 5);
    std::vector<cv::KeyPoint> kps = RandomKeypoints(cv::Size(40, 40), 20, 6);
    kps.emplace_back(-1e7f, 1e7f, 1e6f, 45.0f);
    kps.emplace_back(0.0f, 0.0f, 0.0f, -1.0f);
    cv::Mat d;
    ComputeBoxDescriptors(img, kps, table, 1.0, 1, &d);
    EXPECT_EQ(d.rows, static_cast<int>(kps.size()));
    EXPECT_EQ(DiffBits(d, reference::BoxDescriptors(img, kps, table, 1.0)), 0) << size;
  }
}

TEST(BoxDescriptor, BitOrderIsMsbFirst) {
  BoxTable table = RandomBoxTable(256, 12);
  for (size_t k = 0; k < table.features.size(); ++k) table.features[k].threshold = (k == 0 || k == 9) ? 300.0f : -300.0f;
  cv::Mat patch(32, 32, CV_8U, cv::Scalar(100)), d;
  ComputeBoxDescriptorsFromPatches(patch, table, &d);
  EXPECT_EQ(d.at<uint8_t>(0, 0), 0x80);
  EXPECT_EQ(d.at<uint8_t>(0, 1), 0x40);
  EXPECT_EQ(d.at<uint8_t>(0, 2), 0x00);
}

TEST(BoxDescriptor, PatchModeEqualsKeypointModeOnThePatch) {
  const BoxTable table = RandomBoxTable(512, 13);
  cv::Mat patches(32 * 5, 32, CV_8U);
  for (int i = 0; i < 5; ++i) TestImage(32, 32, 20 + i).copyTo(patches.rowRange(32 * i, 32 * i + 32));
  cv::Mat from_patches;
  ComputeBoxDescriptorsFromPatches(patches, table, &from_patches);
  for (int i = 0; i < 5; ++i) {
    cv::Mat d;
    const cv::Mat patch = patches.rowRange(32 * i, 32 * i + 32);
    ComputeBoxDescriptors(patch, {cv::KeyPoint(15.5f, 15.5f, 32.0f, -1.0f)}, table, 1.0, 1, &d);
    EXPECT_EQ(DiffBits(d, from_patches.row(i)), 0);
    // And the response used by training agrees with the bits.
    for (int k = 0; k < 512; ++k) {
      const bool bit = (from_patches.at<uint8_t>(i, k / 8) >> (7 - k % 8)) & 1;
      EXPECT_EQ(bit, BoxResponse(patch.clone(), table.features[static_cast<size_t>(k)]) <= table.features[static_cast<size_t>(k)].threshold);
    }
  }
}

TEST(HashSift, FastAtan2IsAccurate) {
  double worst = 0;
  for (int i = 0; i < 3600; ++i) {
    const double t = i * 2 * M_PI / 3600 + 1e-4;
    const float x = static_cast<float>(std::cos(t) * 7), y = static_cast<float>(std::sin(t) * 7);
    double e = std::fabs(internal::FastAtan2(y, x) - t);
    e = std::min(e, 2 * M_PI - e);
    worst = std::max(worst, e);
  }
  EXPECT_LT(worst, 2e-5);
  EXPECT_EQ(internal::FastAtan2(0, 0), 0.0f);
}

TEST(HashSift, HistogramMatchesNaiveReference) {
  for (uint64_t seed = 0; seed < 8; ++seed) {
    cv::Mat patch;
    TestImage(32, 32, 40 + seed).convertTo(patch, CV_32F);
    for (float sigma : {0.0f, 0.7f, 1.6f}) {
      float h[128];
      SiftPatchHistogram(patch.ptr<float>(), sigma, h);
      const std::vector<float> ref = reference::SiftHistogram(patch, sigma);
      for (int k = 0; k < 128; ++k) ASSERT_EQ(h[k], ref[static_cast<size_t>(k)]) << k;
      float norm = 0;
      for (float v : h) {
        EXPECT_GE(v, 0.0f);
        EXPECT_LE(v, 255.0f);
        norm += v * v;
      }
      EXPECT_NEAR(std::sqrt(norm), 512.0f, 2.0f);
    }
  }
}

TEST(HashSift, DescriptorsMatchNaiveReferenceBitForBit) {
  const cv::Mat img = TestImage(200, 160, 7);
  const auto all = RandomKeypoints(img.size(), 150, 8);
  // Reference pipeline per pyramid level: pyrDown, blur, rectify at level 0 of
  // that image (halving coordinates and sizes is exact in floating point).
  for (int level = 0; level <= 1; ++level) {
    std::vector<cv::KeyPoint> kps, scaled;
    for (const cv::KeyPoint& kp : all) {
      const float s = kp.size > 0 ? kp.size / 32.0f : 1.0f;
      const int l = s < 1.41f ? 0 : (s >= 1.42f && s < 2.82f ? 1 : -1);
      if (l != level) continue;
      kps.push_back(kp);
      cv::KeyPoint k2 = kp;
      k2.pt *= 1.0f / static_cast<float>(1 << level);
      k2.size /= static_cast<float>(1 << level);
      scaled.push_back(k2);
    }
    ASSERT_GT(kps.size(), 20u);
    cv::Mat level_img = img;
    if (level == 1) cv::pyrDown(img, level_img);
    for (int bits : {256, 512}) {
      const HashSiftTable table = RandomHashSiftTable(bits, 9);
      cv::Mat blurred, d, d2, patches;
      cv::GaussianBlur(level_img, blurred, cv::Size(0, 0), table.sigma, table.sigma, cv::BORDER_REPLICATE);
      ComputeHashSift(img, kps, table, 1.0, 1, &d);
      ComputeHashSift(img, kps, table, 1.0, 2, &d2);
      RectifyPatches(blurred, scaled, 1.0, false, 1, &patches);
      cv::Mat ref_hist(static_cast<int>(kps.size()), 128, CV_32F);
      for (size_t i = 0; i < kps.size(); ++i) {
        const int r = 32 * static_cast<int>(i);
        const std::vector<float> h = reference::SiftHistogram(patches.rowRange(r, r + 32).clone(), 0.0f);
        std::copy(h.begin(), h.end(), ref_hist.ptr<float>(static_cast<int>(i)));
      }
      const cv::Mat ref = reference::HashSiftFromHistograms(ref_hist, table);
      EXPECT_EQ(d.rows, static_cast<int>(kps.size()));
      EXPECT_EQ(DiffBits(d, ref), 0) << bits << " bits, level " << level;
      EXPECT_EQ(DiffBits(d, d2), 0);
    }
  }
}

TEST(HashSift, PatchModeEqualsKeypointModeOnThePatch) {
  const HashSiftTable table = RandomHashSiftTable(256, 10);
  const cv::Mat patch = TestImage(32, 32, 77);
  cv::Mat a, b;
  ComputeHashSiftFromPatches(patch, table, &a);
  ComputeHashSift(patch, {cv::KeyPoint(15.5f, 15.5f, 32.0f, -1.0f)}, table, 1.0, 1, &b);
  EXPECT_EQ(DiffBits(a, b), 0);
}

TEST(HashSift, TinyImagesAreSafe) {
  const HashSiftTable table = RandomHashSiftTable(256, 10);
  for (cv::Size size : {cv::Size(1, 1), cv::Size(7, 2), cv::Size(20, 20)}) {
    const cv::Mat img = TestImage(size.width, size.height, 3);
    std::vector<cv::KeyPoint> kps = RandomKeypoints(cv::Size(30, 30), 10, 4);
    kps.emplace_back(-1e7f, 1e7f, 1e6f, 45.0f);
    cv::Mat d;
    ComputeHashSift(img, kps, table, 6.75, 1, &d);
    EXPECT_EQ(d.rows, static_cast<int>(kps.size()));
  }
}

TEST(LearnedTables, RoundTripAndValidation) {
  const BoxTable box = RandomBoxTable(256, 14, "beblid");
  const BoxTable parsed = ParseBoxTable(FormatBoxTable(box, "test"), "mem");
  EXPECT_EQ(parsed.name, box.name);
  EXPECT_EQ(parsed.kind, "beblid");
  ASSERT_EQ(parsed.features.size(), box.features.size());
  for (size_t k = 0; k < box.features.size(); ++k) EXPECT_TRUE(parsed.features[k] == box.features[k]);
  const HashSiftTable hs = RandomHashSiftTable(256, 15);
  const HashSiftTable hs2 = ParseHashSiftTable(FormatHashSiftTable(hs), "mem");
  EXPECT_EQ(hs2.weights, hs.weights);
  EXPECT_EQ(hs2.sigma, hs.sigma);

  std::string text = FormatBoxTable(box);
  auto expect_io_error = [](const std::string& t, const std::string& needle) {
    try {
      ParseBoxTable(t, "some/path.txt");
      ADD_FAILURE() << "no error for " << needle;
    } catch (const IoError& e) {
      EXPECT_NE(std::string(e.what()).find("some/path.txt"), std::string::npos);
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_io_error("hello 1\n", "lowvis-descriptor-table");
  expect_io_error(text.substr(0, text.size() / 2), "");
  std::string bad = text;
  bad.replace(bad.find("lowvis-descriptor-table 1"), 25, "lowvis-descriptor-table 9");
  expect_io_error(bad, "version");
  bad = text;
  bad.replace(bad.find("features 256"), 12, "features 255");
  expect_io_error(bad, "features");
  // A box leaving the patch.
  bad = text;
  const size_t line = bad.find('\n', bad.find("# x1 y1")) + 1;
  bad.replace(line, bad.find('\n', line) - line, "0 0 5 5 3 1.5");
  expect_io_error(bad, "feature 0");
}

TEST(LearnedTables, EveryShippedTableLoadsAndIsEmbedded) {
  const std::filesystem::path dir = std::filesystem::path(LOWVIS_SOURCE_DIR) / "data" / "descriptors";
  for (const std::string& name : LearnedDescriptorNames()) {
    const std::filesystem::path file = dir / (name + ".txt");
    ASSERT_TRUE(std::filesystem::exists(file)) << file;
    const std::string text = ReadTextFile(file.string());
    ASSERT_TRUE(HasEmbeddedTable(name)) << name << " (rebuild after training)";
    if (name.rfind("hashsift", 0) == 0) {
      const HashSiftTable t = ParseHashSiftTable(text, file.string());
      EXPECT_EQ(t.name, name);
      EXPECT_EQ(EmbeddedHashSiftTable(name).weights, t.weights);
    } else {
      const BoxTable t = ParseBoxTable(text, file.string());
      EXPECT_EQ(t.name, name);
      ASSERT_EQ(EmbeddedBoxTable(name).features.size(), t.features.size());
      for (size_t k = 0; k < t.features.size(); ++k) EXPECT_TRUE(EmbeddedBoxTable(name).features[k] == t.features[k]);
    }
    auto extractor = CreateLearnedDescriptor(name);
    EXPECT_EQ(extractor->Name(), name);
    EXPECT_EQ(CreateAnyDescriptorExtractor(name + "@sift")->Name(), name);
    EXPECT_EQ(DefaultDetectorForAny(name), "orb");
    EXPECT_EQ(extractor->DescriptorBytes() * 8, name.find("512") != std::string::npos ? 512 : 256);
  }
}

TEST(LearnedDescriptor, SplitDetectorSuffix) {
  EXPECT_EQ(SplitDetectorSuffix("beblid-256@sift"), std::make_pair(std::string("beblid-256"), std::string("sift")));
  EXPECT_EQ(SplitDetectorSuffix("bad-512"), std::make_pair(std::string("bad-512"), std::string()));
  EXPECT_EQ(SplitDetectorSuffix("a@b@c"), std::make_pair(std::string("a"), std::string("b@c")));
  EXPECT_EQ(SplitDetectorSuffix(""), std::make_pair(std::string(), std::string()));
  EXPECT_EQ(DefaultDetectorForAny("hashsift-512@akaze"), "akaze");
  EXPECT_EQ(DefaultDetectorForAny("hashsift-512"), "orb");
}

TEST(LearnedDescriptor, InterfaceContract) {
  const cv::Mat img = TestImage(120, 90, 30);
  const BoxTable table = RandomBoxTable(256, 31);
  BoxDescriptorExtractor extractor(table, {});
  std::vector<cv::KeyPoint> kps = RandomKeypoints(img.size(), 30, 32);
  const auto before = kps;
  cv::Mat d;
  extractor.Compute(img, &kps, &d);
  ASSERT_EQ(kps.size(), before.size());
  for (size_t i = 0; i < kps.size(); ++i) EXPECT_EQ(kps[i].pt, before[i].pt);
  EXPECT_EQ(d.rows, static_cast<int>(kps.size()));
  EXPECT_EQ(d.type(), CV_8U);
  std::vector<cv::KeyPoint> none;
  extractor.Compute(img, &none, &d);
  EXPECT_EQ(d.rows, 0);
  EXPECT_EQ(d.cols, 32);
  cv::Mat color;
  cv::cvtColor(img, color, cv::COLOR_GRAY2BGR);
  cv::Mat d_gray, d_color;
  extractor.Compute(img, &kps, &d_gray);
  extractor.Compute(color, &kps, &d_color);
  EXPECT_EQ(DiffBits(d_gray, d_color), 0);
  EXPECT_THROW(extractor.Compute(cv::Mat(10, 10, CV_32F), &kps, &d), std::invalid_argument);
  EXPECT_THROW(CreateLearnedDescriptor("beblid-128"), std::invalid_argument);
  EXPECT_EQ(CreateAnyDescriptorExtractor("orb")->Name(), "orb");
  EXPECT_EQ(AllDescriptorExtractorNames().size(), DescriptorExtractorNames().size() + 6);
}

}  // namespace
}  // namespace lowvis
