#include "lowvis/place/place_database.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "lowvis/core/error.h"

namespace lowvis {
namespace {
namespace fs = std::filesystem;

class PlaceDatabaseTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("lowvis_placedb_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    path_ = (dir_ / "places.lvdb").string();
  }
  void TearDown() override { fs::remove_all(dir_); }

  static cv::Mat Row(float a, float b, float c) {
    cv::Mat m = (cv::Mat_<float>(1, 3) << a, b, c);
    return m / cv::norm(m);
  }
  // Three places along the axes.
  void Fill() {
    PlaceDatabase db = PlaceDatabase::Create(path_, "test-desc", 3, GlobalSimilarity::kCosine, true);
    db.Add("x.png", Row(1, 0, 0));
    db.Add("y.png", Row(0, 1, 0));
    db.Add("z.png", Row(0, 0, 1));
  }
  uintmax_t Size() const { return fs::file_size(path_); }
  void Truncate(uintmax_t size) const { fs::resize_file(path_, size); }
  void Corrupt(uintmax_t offset) const {
    std::fstream f(path_, std::ios::in | std::ios::out | std::ios::binary);
    f.seekg(static_cast<std::streamoff>(offset));
    char c;
    f.get(c);
    f.seekp(static_cast<std::streamoff>(offset));
    f.put(static_cast<char>(c ^ 0x5a));
  }

  fs::path dir_;
  std::string path_;
};

TEST_F(PlaceDatabaseTest, SaveReopenQuery) {
  Fill();
  const PlaceDatabase db = PlaceDatabase::Open(path_);
  EXPECT_EQ(db.descriptor_name(), "test-desc");
  EXPECT_EQ(db.Dimensions(), 3);
  ASSERT_EQ(db.size(), 3u);
  EXPECT_EQ(db.label(1), "y.png");
  EXPECT_EQ(db.torn_tail_bytes(), 0u);
  const std::vector<PlaceMatch> m = db.Query(Row(0.2f, 1, 0.1f), 2);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0].index, 1);
  EXPECT_EQ(m[1].index, 0);
  EXPECT_NEAR(m[0].score, 1 / std::sqrt(1.05), 1e-6);
  EXPECT_EQ(db.Query(Row(1, 0, 0), 10).size(), 3u);
  EXPECT_TRUE(db.Query(cv::Mat(), 3).empty());
  EXPECT_THROW(db.Query(cv::Mat::ones(1, 4, CV_32F), 1), std::invalid_argument);
}

TEST_F(PlaceDatabaseTest, CreateNeverOverwritesUnlessAsked) {
  Fill();
  EXPECT_THROW(PlaceDatabase::Create(path_, "test-desc", 3, GlobalSimilarity::kCosine), IoError);
  EXPECT_EQ(PlaceDatabase::Open(path_).size(), 3u);
  PlaceDatabase::Create(path_, "other", 2, GlobalSimilarity::kNegativeSad, true);
  const PlaceDatabase db = PlaceDatabase::Open(path_);
  EXPECT_EQ(db.size(), 0u);
  EXPECT_EQ(db.Similarity(), GlobalSimilarity::kNegativeSad);
}

TEST_F(PlaceDatabaseTest, InterruptedAddKeepsEveryCompleteEntry) {
  Fill();
  const uintmax_t full = Size();
  const uintmax_t record = 12 + 5 + 12 + 8;  // "z.png", 3 floats
  // Every cut inside the last record: the first two entries survive, the
  // torn tail is reported and the next Add repairs the file.
  for (uintmax_t cut = full - record + 1; cut < full; cut += 3) {
    Fill();
    Truncate(cut);
    PlaceDatabase db = PlaceDatabase::Open(path_);
    ASSERT_EQ(db.size(), 2u) << "cut at " << cut;
    EXPECT_EQ(db.torn_tail_bytes(), cut - (full - record));
    db.Add("w.png", Row(1, 1, 0));
    const PlaceDatabase again = PlaceDatabase::Open(path_);
    ASSERT_EQ(again.size(), 3u);
    EXPECT_EQ(again.label(2), "w.png");
    EXPECT_EQ(again.torn_tail_bytes(), 0u);
    EXPECT_EQ(Size(), full);
  }
}

TEST_F(PlaceDatabaseTest, CorruptionIsAClearErrorNamingThePath) {
  Fill();
  const uintmax_t full = Size();
  const uintmax_t record = 37;
  // A flipped byte in a record followed by more records: corrupt.
  Corrupt(full - 2 * record + 14);
  try {
    PlaceDatabase::Open(path_);
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_EQ(e.path(), path_);
    EXPECT_NE(std::string(e.what()).find("record 1"), std::string::npos) << e.what();
  }
  // Header damage.
  Fill();
  Corrupt(13);
  EXPECT_THROW(PlaceDatabase::Open(path_), IoError);
  Fill();
  Corrupt(0);
  EXPECT_THROW(PlaceDatabase::Open(path_), IoError);
  // Truncated inside the header; empty file; missing file.
  Fill();
  Truncate(20);
  EXPECT_THROW(PlaceDatabase::Open(path_), IoError);
  Truncate(0);
  EXPECT_THROW(PlaceDatabase::Open(path_), IoError);
  EXPECT_THROW(PlaceDatabase::Open((dir_ / "missing.lvdb").string()), IoError);
  // Every truncation and every single-byte flip: never a crash, only an
  // IoError or a database whose entries are a prefix of the original.
  Fill();
  std::vector<char> bytes(Size());
  {
    std::ifstream in(path_, std::ios::binary);
    in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  }
  for (size_t i = 0; i < bytes.size(); ++i) {
    for (int mode = 0; mode < 2; ++mode) {
      std::vector<char> b(bytes.begin(), mode == 0 ? bytes.begin() + static_cast<std::ptrdiff_t>(i) : bytes.end());
      if (mode == 1) b[i] = static_cast<char>(b[i] ^ 0x01);
      {
        std::ofstream out(path_, std::ios::binary | std::ios::trunc);
        out.write(b.data(), static_cast<std::streamsize>(b.size()));
      }
      try {
        const PlaceDatabase db = PlaceDatabase::Open(path_);
        EXPECT_LE(db.size(), 3u);
        if (db.size() > 0) {
          EXPECT_EQ(db.label(0), "x.png");
        }
      } catch (const IoError& e) {
        EXPECT_EQ(e.path(), path_);
      }
    }
  }
}

TEST_F(PlaceDatabaseTest, BadArguments) {
  PlaceDatabase db = PlaceDatabase::Create(path_, "d", 3, GlobalSimilarity::kCosine);
  EXPECT_THROW(db.Add("a", cv::Mat::ones(1, 4, CV_32F)), std::invalid_argument);
  EXPECT_THROW(db.Add("a", cv::Mat::ones(1, 3, CV_64F)), std::invalid_argument);
  EXPECT_THROW(db.Add(std::string("a\0b", 3), Row(1, 0, 0)), std::invalid_argument);
  EXPECT_THROW(PlaceDatabase::Create((dir_ / "x").string(), "", 3, GlobalSimilarity::kCosine), std::invalid_argument);
  EXPECT_THROW(PlaceDatabase::Create((dir_ / "y").string(), "d", 0, GlobalSimilarity::kCosine), std::invalid_argument);
  EXPECT_THROW(PlaceDatabase::Create((dir_ / "no" / "such" / "dir.lvdb").string(), "d", 3, GlobalSimilarity::kCosine),
               IoError);
  EXPECT_EQ(PlaceDatabase::Open(path_).size(), 0u);
}

}  // namespace
}  // namespace lowvis
