#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "lowvis/features/brief.h"
#include "lowvis/features/test_images.h"

namespace lowvis {
namespace {

// Naive reference of BriefExtractor: direct pixel sums over clipped boxes.
cv::Mat NaiveBrief(const BriefExtractor& e, const cv::Mat& img, const std::vector<cv::KeyPoint>& kps) {
  const BriefOptions& o = e.options();
  cv::Mat d = cv::Mat::zeros(static_cast<int>(kps.size()), o.bits / 8, CV_8U);
  for (size_t i = 0; i < kps.size(); ++i) {
    const cv::KeyPoint& kp = kps[i];
    const double s = kp.size > 0 ? o.patch_scale * kp.size / o.patch_size : 1.0;
    double c = 1, sn = 0;
    if (o.steered && kp.angle >= 0) {
      c = std::cos(kp.angle * CV_PI / 180);
      sn = std::sin(kp.angle * CV_PI / 180);
    }
    const int r = static_cast<int>(std::lround(s * o.box_radius));
    auto mean = [&](int u, int v) {
      const double cu = s * c, su = s * sn;
      const int x = static_cast<int>(std::floor(kp.pt.x + (cu * u - su * v) + 0.5));
      const int y = static_cast<int>(std::floor(kp.pt.y + (su * u + cu * v) + 0.5));
      const int x0 = std::clamp(x - r, 0, img.cols - 1), x1 = std::clamp(x + r, 0, img.cols - 1);
      const int y0 = std::clamp(y - r, 0, img.rows - 1), y1 = std::clamp(y + r, 0, img.rows - 1);
      double sum = 0;
      for (int yy = y0; yy <= y1; ++yy)
        for (int xx = x0; xx <= x1; ++xx) sum += img.at<uint8_t>(yy, xx);
      return sum / ((x1 - x0 + 1) * (y1 - y0 + 1));
    };
    for (int k = 0; k < o.bits; ++k) {
      const auto& t = e.pattern()[static_cast<size_t>(k)];
      if (mean(t.x1, t.y1) < mean(t.x2, t.y2)) {
        d.at<uint8_t>(static_cast<int>(i), k / 8) |= static_cast<uint8_t>(0x80 >> (k % 8));
      }
    }
  }
  return d;
}

std::vector<cv::KeyPoint> SomeKeypoints(const cv::Mat& img) {
  std::vector<cv::KeyPoint> kps;
  Rng rng(5);
  for (int i = 0; i < 200; ++i) {
    // Interior, near and beyond the border, several sizes and angles.
    kps.emplace_back(static_cast<float>(rng.Uniform(-10, img.cols + 10)),
                     static_cast<float>(rng.Uniform(-10, img.rows + 10)),
                     static_cast<float>(rng.Uniform(0, 90)), static_cast<float>(rng.Uniform(-1, 360)));
  }
  kps.emplace_back(200.f, 150.f, 0.f, -1.f);   // size 0: scale 1
  kps.emplace_back(200.f, 150.f, 31.f, -1.f);  // no angle
  kps.emplace_back(1e7f, -1e7f, 1e6f, 10.f);   // absurd but finite
  return kps;
}

TEST(BriefExtractor, MatchesANaiveReferenceBitForBit) {
  const cv::Mat img = testing::TexturedImage();
  for (const bool steered : {false, true}) {
    for (const double scale : {1.0, 5.0}) {
      BriefOptions o;
      o.steered = steered;
      o.patch_scale = scale;
      const BriefExtractor e(o);
      std::vector<cv::KeyPoint> kps = SomeKeypoints(img);
      const std::vector<cv::KeyPoint> input = kps;
      cv::Mat d;
      e.Compute(img, &kps, &d);
      ASSERT_EQ(kps.size(), input.size());  // nothing removed
      EXPECT_EQ(cv::norm(d, NaiveBrief(e, img, input), cv::NORM_HAMMING), 0.0)
          << "steered=" << steered << " scale=" << scale;
    }
  }
}

TEST(BriefExtractor, PatternIsAFixedSeededGaussian) {
  const BriefExtractor a{BriefOptions{}}, b{BriefOptions{}};
  ASSERT_EQ(a.pattern().size(), 256u);
  double sum = 0, sq = 0;
  for (size_t i = 0; i < a.pattern().size(); ++i) {
    const auto& t = a.pattern()[i];
    EXPECT_EQ(t.x1, b.pattern()[i].x1);
    EXPECT_EQ(t.y2, b.pattern()[i].y2);
    for (const int v : {t.x1, t.y1, t.x2, t.y2}) {
      EXPECT_LE(std::abs(v), 13);  // box of radius 2 inside the 32 px patch
      sum += v;
      sq += v * v;
    }
    EXPECT_FALSE(t.x1 == t.x2 && t.y1 == t.y2);
  }
  const double n = 4.0 * 256, mean = sum / n, sd = std::sqrt(sq / n - mean * mean);
  EXPECT_NEAR(mean, 0.0, 0.8);
  EXPECT_NEAR(sd, 32 / 5.0, 1.0);  // sigma = S/5, slightly less after truncation at 13
  // The first test of the default pattern: a regression guard on the bit
  // definition (change it only with a documented format change).
  BriefOptions other;
  other.seed = 1;
  EXPECT_NE(BriefExtractor(other).pattern()[0].x1 * 1000 + BriefExtractor(other).pattern()[0].y1,
            a.pattern()[0].x1 * 1000 + a.pattern()[0].y1);
}

TEST(BriefExtractor, BitOrderIsMsbFirst) {
  // An image that is bright only around the first test's second point gives
  // bit 0 = 1 (mean(p) < mean(q)): the MSB of byte 0.
  const BriefExtractor e{BriefOptions{}};
  const auto& t = e.pattern()[0];
  cv::Mat img(101, 101, CV_8UC1, cv::Scalar(10));
  cv::rectangle(img, cv::Rect(50 + t.x2 - 2, 50 + t.y2 - 2, 5, 5), cv::Scalar(250), cv::FILLED);
  std::vector<cv::KeyPoint> kps = {cv::KeyPoint(50.f, 50.f, 32.f, -1.f)};
  cv::Mat d;
  e.Compute(img, &kps, &d);
  EXPECT_EQ(d.at<uint8_t>(0, 0) & 0x80, 0x80);
}

TEST(BriefExtractor, SteeredIsRotationInvariant) {
  const cv::Mat img = testing::TexturedImage();
  cv::Mat rot;
  cv::rotate(img, rot, cv::ROTATE_90_CLOCKWISE);  // (x, y) -> (H - 1 - y, x)
  BriefOptions o;
  o.steered = true;
  const BriefExtractor steered(o);
  const BriefExtractor plain{BriefOptions{}};
  std::vector<cv::KeyPoint> a, b;
  Rng rng(2);
  for (int i = 0; i < 100; ++i) {
    const int x = rng.UniformInt(40, img.cols - 41), y = rng.UniformInt(40, img.rows - 41);
    const float angle = static_cast<float>(rng.UniformInt(0, 269));
    a.emplace_back(static_cast<float>(x), static_cast<float>(y), 31.f, angle);
    b.emplace_back(static_cast<float>(img.rows - 1 - y), static_cast<float>(x), 31.f, angle + 90.f);
  }
  cv::Mat da, db, pa, pb;
  steered.Compute(img, &a, &da);
  steered.Compute(rot, &b, &db);
  plain.Compute(img, &a, &pa);
  plain.Compute(rot, &b, &pb);
  double steered_dist = 0, plain_dist = 0;
  for (int i = 0; i < da.rows; ++i) {
    steered_dist += cv::norm(da.row(i), db.row(i), cv::NORM_HAMMING);
    plain_dist += cv::norm(pa.row(i), pb.row(i), cv::NORM_HAMMING);
  }
  EXPECT_LT(steered_dist / da.rows, 10);   // of 256 bits: the same pattern up to rounding
  EXPECT_GT(plain_dist / da.rows, 80);     // unsteered: near-random
}

TEST(BriefExtractor, OptionsAreValidated) {
  auto bad = [](auto change) {
    BriefOptions o;
    change(o);
    EXPECT_THROW(BriefExtractor{o}, std::invalid_argument);
  };
  bad([](BriefOptions& o) { o.bits = 100; });
  bad([](BriefOptions& o) { o.patch_size = 8; });
  bad([](BriefOptions& o) { o.box_radius = 9; });
  bad([](BriefOptions& o) { o.patch_scale = 0; });
  bad([](BriefOptions& o) { o.patch_scale = std::nan(""); });
  for (const int bits : {128, 512}) {
    BriefOptions o;
    o.bits = bits;
    EXPECT_EQ(BriefExtractor(o).DescriptorBytes(), bits / 8);
  }
}

TEST(CreateDescriptorExtractor, NamesDefaultsAndPatchScales) {
  EXPECT_EQ(DefaultDetectorFor("brief"), "orb");
  EXPECT_EQ(DefaultDetectorFor("orb"), "orb");
  EXPECT_EQ(DefaultDetectorFor("sift"), "sift");
  EXPECT_EQ(DefaultDetectorFor("akaze"), "akaze");
  EXPECT_EQ(DefaultDetectorFor("kaze"), "kaze");
  EXPECT_EQ(DefaultDetectorFor("brisk"), "brisk");
  EXPECT_THROW(DefaultDetectorFor("surf"), std::invalid_argument);
  EXPECT_THROW(CreateDescriptorExtractor("surf"), std::invalid_argument);
  EXPECT_THROW(CreateDescriptorExtractor("brief", "surf"), std::invalid_argument);
  const auto brief = CreateDescriptorExtractor("brief", "sift");
  EXPECT_EQ(dynamic_cast<const BriefExtractor&>(*brief).options().patch_scale, 6.75);
  EXPECT_EQ(dynamic_cast<const BriefExtractor&>(*CreateDescriptorExtractor("brief")).options().patch_scale, 1.0);
}

TEST(RegisterDescriptorExtractor, AddsANamedExtractor) {
  RegisterDescriptorExtractor(
      "test-brief-512",
      [](const std::string& detector) {
        BriefOptions o;
        o.bits = 512;
        o.patch_scale = DefaultPatchScale(detector);
        return std::make_unique<BriefExtractor>(o);
      },
      "sift");
  const std::vector<std::string> names = DescriptorExtractorNames();
  EXPECT_EQ(names.back(), "test-brief-512");
  EXPECT_EQ(DefaultDetectorFor("test-brief-512"), "sift");
  const auto e = CreateDescriptorExtractor("test-brief-512", "kaze");
  EXPECT_EQ(e->DescriptorBytes(), 64);
  EXPECT_EQ(dynamic_cast<const BriefExtractor&>(*e).options().patch_scale, 6.25);
  EXPECT_THROW(RegisterDescriptorExtractor("orb", [](const std::string&) { return nullptr; }),
               std::invalid_argument);
  EXPECT_THROW(RegisterDescriptorExtractor("x", DescriptorFactory()), std::invalid_argument);
}

TEST(OpenCvAdapters, AkazeAndKazeRejectForeignKeypoints) {
  const cv::Mat img = testing::TexturedImage();
  std::vector<cv::KeyPoint> orb;
  CreateKeypointDetector("orb", 100)->Detect(img, &orb);
  for (const char* name : {"akaze", "kaze"}) {
    cv::Mat d;
    std::vector<cv::KeyPoint> k = orb;
    try {
      CreateDescriptorExtractor(name)->Compute(img, &k, &d);
      ADD_FAILURE() << name << " accepted ORB keypoints";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(std::string("keypoints of the ") + name + " detector"),
                std::string::npos)
          << e.what();
    }
  }
}

TEST(OpenCvAdapters, OwnKeypointsGiveOpenCvsDescriptors) {
  // On keypoints of their own detector the adapters give exactly what
  // OpenCV gives (SIFT keeps SIFT's packed octaves).
  const cv::Mat img = testing::TexturedImage();
  for (const char* name : {"sift", "akaze", "brisk"}) {
    std::vector<cv::KeyPoint> kps;
    CreateKeypointDetector(name, 300)->Detect(img, &kps);
    std::vector<cv::KeyPoint> ref = kps;
    cv::Mat expected, d;
    cv::Ptr<cv::Feature2D> f;
    if (std::string(name) == "sift") f = cv::SIFT::create();
    if (std::string(name) == "akaze") f = cv::AKAZE::create();
    if (std::string(name) == "brisk") f = cv::BRISK::create();
    f->compute(img, ref, expected);
    CreateDescriptorExtractor(name)->Compute(img, &kps, &d);
    ASSERT_EQ(kps.size(), ref.size()) << name;
    ASSERT_EQ(d.size(), expected.size()) << name;
    EXPECT_EQ(cv::norm(d, expected, cv::NORM_INF), 0.0) << name;
  }
}

TEST(OpenCvAdapters, OrbAndSiftDescribeForeignKeypoints) {
  // ORB on SIFT keypoints and SIFT on ORB keypoints: octaves are derived from
  // the size, the output keypoints keep their own.
  const cv::Mat img = testing::TexturedImage();
  std::vector<cv::KeyPoint> sift, orb;
  CreateKeypointDetector("sift", 300)->Detect(img, &sift);
  CreateKeypointDetector("orb-grid", 300)->Detect(img, &orb);
  cv::Mat d;
  std::vector<cv::KeyPoint> k = sift;
  CreateDescriptorExtractor("orb")->Compute(img, &k, &d);
  EXPECT_EQ(d.rows, static_cast<int>(k.size()));
  EXPECT_GT(k.size(), sift.size() / 2);
  k = orb;
  CreateDescriptorExtractor("sift")->Compute(img, &k, &d);
  ASSERT_EQ(k.size(), orb.size());
  for (size_t i = 0; i < k.size(); ++i) EXPECT_EQ(k[i].octave, orb[i].octave);
  // ORB keeps every keypoint of our detectors (>= 16 level px from the border).
  k = orb;
  CreateDescriptorExtractor("orb")->Compute(img, &k, &d);
  EXPECT_EQ(k.size(), orb.size());
}

}  // namespace
}  // namespace lowvis
