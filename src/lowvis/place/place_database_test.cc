#include "lowvis/place/place_database.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <random>
#include <thread>

#include "lowvis/core/error.h"

namespace lowvis {
namespace {
namespace fs = std::filesystem;

using Bytes = std::vector<uint8_t>;

// The layout constants of format version 2 (place_database.h).
constexpr size_t kRecordsStart = 3 * 4096;
constexpr size_t kSlot0 = 4096, kSlot1 = 8192, kSlotBytes = 40;
constexpr size_t kRecord = 12 + 5 + 12 + 8;  // "x.png" and 3 floats

Bytes ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return Bytes(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void WriteBytes(const std::string& path, const Bytes& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good()) << path;
}

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

bool AnyContains(const std::vector<std::string>& lines, const std::string& part) {
  for (const std::string& l : lines) {
    if (Contains(l, part)) return true;
  }
  return false;
}

// FNV-1a 64, written again for the hand-made old-format files.
uint64_t Fnv(const Bytes& b, size_t from) {
  uint64_t h = 1469598103934665603ULL;
  for (size_t i = from; i < b.size(); ++i) {
    h ^= b[i];
    h *= 1099511628211ULL;
  }
  return h;
}

void Put(Bytes* b, const void* p, size_t n) {
  const auto* c = static_cast<const uint8_t*>(p);
  b->insert(b->end(), c, c + n);
}
void Put32(Bytes* b, uint32_t v) { Put(b, &v, 4); }
void Put64(Bytes* b, uint64_t v) { Put(b, &v, 8); }

// A format version 1 file (the layout before commit slots): the header, then
// the records directly; cosine similarity, 3 dimensions.
Bytes Version1Bytes(const std::string& name,
                    const std::vector<std::string>& labels,
                    const std::vector<cv::Mat>& rows) {
  Bytes b;
  Put(&b, "LVPLACE1", 8);
  Put32(&b, 1);
  Put32(&b, 3);
  Put32(&b, 0);
  Put32(&b, static_cast<uint32_t>(name.size()));
  Put(&b, name.data(), name.size());
  Put64(&b, Fnv(b, 0));
  for (size_t i = 0; i < labels.size(); ++i) {
    const size_t at = b.size();
    Put(&b, "REC1", 4);
    Put32(&b, static_cast<uint32_t>(labels[i].size()));
    Put32(&b, 3);
    Put(&b, labels[i].data(), labels[i].size());
    Put(&b, rows[i].ptr<float>(0), 12);
    Put64(&b, Fnv(b, at));
  }
  return b;
}

cv::Mat Row(float a, float b, float c) {
  cv::Mat m = (cv::Mat_<float>(1, 3) << a, b, c);
  return m / cv::norm(m);
}

bool SameRow(const cv::Mat& a, const cv::Mat& b) {
  return a.type() == CV_32F && b.type() == CV_32F && a.cols == b.cols && a.rows == 1 && b.rows == 1 &&
         std::memcmp(a.ptr(), b.ptr(), a.cols * sizeof(float)) == 0;
}

// The three places of Fill(): labels and descriptors, bit for bit.
::testing::AssertionResult HasTheThreePlaces(const PlaceDatabase& db) {
  const char* labels[] = {"x.png", "y.png", "z.png"};
  const cv::Mat rows[] = {Row(1, 0, 0), Row(0, 1, 0), Row(0, 0, 1)};
  if (db.size() < 3) return ::testing::AssertionFailure() << db.size() << " places";
  for (int i = 0; i < 3; ++i) {
    if (db.label(static_cast<size_t>(i)) != labels[i]) {
      return ::testing::AssertionFailure() << "label " << i << " is " << db.label(static_cast<size_t>(i));
    }
    if (!SameRow(db.descriptors().row(i), rows[i]))
      return ::testing::AssertionFailure() << "descriptor " << i;
  }
  return ::testing::AssertionSuccess();
}

class PlaceDatabaseTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("lowvis_placedb_" + std::to_string(::getpid()) + "_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    path_ = (dir_ / "places.lvdb").string();
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Three places along the axes (and a fourth, w.png).
  void Fill(bool fourth = false) const {
    PlaceDatabase db = PlaceDatabase::Create(path_, "test-desc", 3, GlobalSimilarity::kCosine, true);
    db.Add("x.png", Row(1, 0, 0));
    db.Add("y.png", Row(0, 1, 0));
    db.Add("z.png", Row(0, 0, 1));
    if (fourth) db.Add("w.png", Row(1, 1, 0));
  }
  uintmax_t Size() const { return fs::file_size(path_); }
  void Truncate(uintmax_t size) const { fs::resize_file(path_, size); }
  void Flip(uintmax_t offset, uint8_t mask = 0x5a) const {
    std::fstream f(path_, std::ios::in | std::ios::out | std::ios::binary);
    f.seekg(static_cast<std::streamoff>(offset));
    char c;
    f.get(c);
    f.seekp(static_cast<std::streamoff>(offset));
    f.put(static_cast<char>(c ^ mask));
  }
  // The IoError of opening the database; fails the test if there is none.
  std::string OpenError(PlaceDatabase::Access access = PlaceDatabase::Access::kRead) const {
    try {
      PlaceDatabase::Open(path_, access);
    } catch (const IoError& e) {
      EXPECT_EQ(e.path(), path_);
      return e.what();
    }
    ADD_FAILURE() << "expected an IoError";
    return "";
  }

  fs::path dir_;
  std::string path_;
};

TEST_F(PlaceDatabaseTest, SaveReopenQuery) {
  Fill();
  const PlaceDatabase db = PlaceDatabase::Open(path_);
  EXPECT_EQ(db.descriptor_name(), "test-desc");
  EXPECT_EQ(db.Dimensions(), 3);
  EXPECT_EQ(db.format_version(), 2);
  ASSERT_EQ(db.size(), 3u);
  EXPECT_TRUE(HasTheThreePlaces(db));
  EXPECT_EQ(db.torn_tail_bytes(), 0u);
  EXPECT_TRUE(db.warnings().empty());
  EXPECT_EQ(Size(), kRecordsStart + 3 * kRecord);
  const std::vector<PlaceMatch> m = db.Query(Row(0.2f, 1, 0.1f), 2);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0].index, 1);
  EXPECT_EQ(m[1].index, 0);
  EXPECT_NEAR(m[0].score, 1 / std::sqrt(1.05), 1e-6);
  EXPECT_EQ(db.Query(Row(1, 0, 0), 10).size(), 3u);
  EXPECT_TRUE(db.Query(cv::Mat(), 3).empty());
  EXPECT_THROW(db.Query(cv::Mat::ones(1, 4, CV_32F), 1), std::invalid_argument);
  // Reopened for appending, the places are the same and a new one follows.
  PlaceDatabase w = PlaceDatabase::Open(path_, PlaceDatabase::Access::kAppend);
  w.Add("w.png", Row(1, 1, 0));
  EXPECT_EQ(w.size(), 4u);
  const PlaceDatabase again = PlaceDatabase::Open(path_);
  EXPECT_TRUE(HasTheThreePlaces(again));
  ASSERT_EQ(again.size(), 4u);
  EXPECT_EQ(again.label(3), "w.png");
}

TEST_F(PlaceDatabaseTest, CreateNeverOverwritesUnlessAsked) {
  Fill();
  EXPECT_THROW(PlaceDatabase::Create(path_, "test-desc", 3, GlobalSimilarity::kCosine), IoError);
  EXPECT_EQ(PlaceDatabase::Open(path_).size(), 3u);
  PlaceDatabase::Create(path_, "other", 2, GlobalSimilarity::kNegativeSad, true);
  const PlaceDatabase db = PlaceDatabase::Open(path_);
  EXPECT_EQ(db.size(), 0u);
  EXPECT_EQ(db.Similarity(), GlobalSimilarity::kNegativeSad);
  EXPECT_FALSE(fs::exists(path_ + ".tmp"));
}

// A true torn tail: bytes of a fourth record that was never committed, at
// every length, and garbage shorter and longer than a record.
TEST_F(PlaceDatabaseTest, TornTailPastTheCommitIsDroppedWithANoteAndReplacedByTheNextAdd) {
  Fill(true);
  const Bytes four = ReadBytes(path_);
  Fill();
  const Bytes three = ReadBytes(path_);
  ASSERT_EQ(four.size(), three.size() + kRecord);
  std::vector<Bytes> tails;
  for (size_t k = 1; k < kRecord; ++k)
    tails.emplace_back(four.begin() + three.size(), four.begin() + three.size() + k);
  tails.emplace_back(10, 0xab);
  tails.emplace_back(3 * kRecord, 0xab);
  tails.emplace_back(kRecord, 0);
  for (const Bytes& tail : tails) {
    Bytes b = three;
    b.insert(b.end(), tail.begin(), tail.end());
    WriteBytes(path_, b);
    {
      PlaceDatabase db = PlaceDatabase::Open(path_, PlaceDatabase::Access::kAppend);
      ASSERT_EQ(db.size(), 3u) << tail.size();
      EXPECT_TRUE(HasTheThreePlaces(db));
      EXPECT_EQ(db.torn_tail_bytes(), tail.size());
      ASSERT_EQ(db.warnings().size(), 1u);
      EXPECT_TRUE(Contains(db.warnings()[0], "ignoring " + std::to_string(tail.size()) + " bytes"))
          << db.warnings()[0];
      EXPECT_EQ(ReadBytes(path_), b);  // Open changes nothing
      db.Add("w.png", Row(1, 1, 0));
    }
    // The next add replaced the tail: the file is the one a clean add writes.
    EXPECT_EQ(ReadBytes(path_), four) << tail.size();
    const PlaceDatabase again = PlaceDatabase::Open(path_);
    EXPECT_EQ(again.size(), 4u);
    EXPECT_TRUE(again.warnings().empty());
  }
}

// An add stopped after its record was written but before (or while) its
// commit was written: the record is kept, and the next add commits it.
TEST_F(PlaceDatabaseTest, ARecordWrittenButNotCommittedIsKeptAndCommittedByTheNextAdd) {
  Fill(true);
  const Bytes four = ReadBytes(path_);
  Fill();
  const Bytes three = ReadBytes(path_);
  // The fourth add wrote its commit into slot 1 (sequence 5); try every
  // partial write of it, and a lost block.
  std::vector<Bytes> files;
  for (size_t k = 0; k <= kSlotBytes; ++k) {
    Bytes b = three;
    b.insert(b.end(), four.begin() + three.size(), four.end());
    std::copy(four.begin() + kSlot1, four.begin() + kSlot1 + k, b.begin() + kSlot1);
    files.push_back(b);
  }
  Bytes lost = files[0];
  std::fill(lost.begin() + kSlot1, lost.begin() + kSlot1 + 4096, 0xff);
  files.push_back(lost);
  for (size_t f = 0; f < files.size(); ++f) {
    WriteBytes(path_, files[f]);
    const bool committed = files[f] == four;
    {
      PlaceDatabase db = PlaceDatabase::Open(path_);
      ASSERT_EQ(db.size(), 4u) << f;
      EXPECT_TRUE(HasTheThreePlaces(db));
      EXPECT_EQ(db.label(3), "w.png");
      EXPECT_EQ(db.torn_tail_bytes(), 0u);
      if (!committed) {
        EXPECT_TRUE(AnyContains(db.warnings(), "kept 1 place")) << f;
      }
      db.Add("v.png", Row(0, 1, 1));
    }
    const PlaceDatabase again = PlaceDatabase::Open(path_);
    ASSERT_EQ(again.size(), 5u);
    EXPECT_EQ(again.label(3), "w.png");
    EXPECT_EQ(again.label(4), "v.png");
    EXPECT_TRUE(again.warnings().empty()) << again.warnings()[0];
  }
}

// Every byte of a 3-place file flipped (xor 0xff, xor 0x01) and every
// truncation: Open returns the three places unchanged or throws an IoError;
// a committed place is never dropped.
TEST_F(PlaceDatabaseTest, EveryFlippedByteAndEveryTruncationKeepsOrReportsEveryPlace) {
  Fill();
  const Bytes bytes = ReadBytes(path_);
  const std::string copy = (dir_ / "copy.lvdb").string();
  const int fd = ::open(path_.c_str(), O_RDWR);
  ASSERT_GE(fd, 0);
  auto put = [&](size_t at, const uint8_t* p, size_t n) {
    ASSERT_EQ(::pwrite(fd, p, n, static_cast<off_t>(at)), static_cast<ssize_t>(n));
  };
  size_t flips = 0, kept = 0, reported = 0;
  for (size_t i = 0; i < bytes.size(); ++i) {
    for (const uint8_t mask : {uint8_t{0xff}, uint8_t{0x01}}) {
      const uint8_t flipped = bytes[i] ^ mask;
      put(i, &flipped, 1);
      ++flips;
      try {
        const PlaceDatabase db = PlaceDatabase::Open(path_);
        ++kept;
        EXPECT_EQ(db.size(), 3u) << "byte " << i;
        EXPECT_TRUE(HasTheThreePlaces(db)) << "byte " << i;
        // Only padding and commit slots can be damaged without an error.
        EXPECT_TRUE((i >= 41 && i < kRecordsStart)) << "byte " << i;
        const bool in_slot =
            (i >= kSlot0 && i < kSlot0 + kSlotBytes) || (i >= kSlot1 && i < kSlot1 + kSlotBytes);
        if (in_slot) {
          // A damaged slot: the next add still appends and commits correctly.
          EXPECT_FALSE(db.warnings().empty()) << "byte " << i;
          Bytes b = bytes;
          b[i] = flipped;
          WriteBytes(copy, b);
          {
            PlaceDatabase w = PlaceDatabase::Open(copy);
            w.Add("w.png", Row(1, 1, 0));
          }
          const PlaceDatabase again = PlaceDatabase::Open(copy);
          EXPECT_TRUE(HasTheThreePlaces(again)) << "byte " << i;
          EXPECT_EQ(again.size(), 4u) << "byte " << i;
          EXPECT_TRUE(again.warnings().empty()) << "byte " << i;
        } else {
          EXPECT_TRUE(db.warnings().empty()) << "byte " << i;
        }
      } catch (const IoError& e) {
        ++reported;
        EXPECT_EQ(e.path(), path_);
        if (i >= kRecordsStart) {
          EXPECT_TRUE(Contains(e.what(), "record " + std::to_string((i - kRecordsStart) / kRecord)))
              << "byte " << i << ": " << e.what();
        }
      }
      put(i, &bytes[i], 1);
    }
  }
  size_t truncations = 0;
  for (size_t n = 0; n < bytes.size(); ++n) {
    ASSERT_EQ(::ftruncate(fd, static_cast<off_t>(n)), 0);
    ++truncations;
    // Every truncation cuts a committed record (or the header): an error.
    try {
      PlaceDatabase::Open(path_);
      ADD_FAILURE() << "truncated to " << n << " bytes: no error";
    } catch (const IoError& e) {
      EXPECT_EQ(e.path(), path_);
      if (n >= kRecordsStart) {
        EXPECT_TRUE(Contains(e.what(), "truncated")) << n << ": " << e.what();
      }
    }
    put(n, bytes.data() + n, bytes.size() - n);
  }
  ::close(fd);
  EXPECT_EQ(ReadBytes(path_), bytes);
  EXPECT_EQ(flips, 2 * bytes.size());
  EXPECT_EQ(kept + reported, flips);
  std::cout << "[ info ] " << bytes.size() << "-byte file: " << flips << " flips (" << kept
            << " read with all 3 places unchanged, " << reported << " IoError), " << truncations
            << " truncations (all IoError)\n";
}

TEST_F(PlaceDatabaseTest, CorruptionInsideTheCommitIsAnErrorNamingTheRecordAndNothingIsTruncated) {
  const size_t r0 = kRecordsStart, r1 = r0 + kRecord, r2 = r1 + kRecord;
  struct Case {
    size_t offset;
    const char* what;
  };
  // The last record's checksum (taken for a torn tail before version 2), a
  // label length, a label byte, a descriptor byte, a record magic.
  for (const Case c : {Case{r2 + kRecord - 1, "record 2 at byte offset 12362 (checksum mismatch"},
                       Case{r2 + 4, "record 2 at byte offset 12362"},
                       Case{r0 + 4, "record 0 at byte offset 12288"},
                       Case{r1 + 14, "record 1 at byte offset 12325 (checksum mismatch"},
                       Case{r1 + 20, "record 1 at byte offset 12325 (checksum mismatch"},
                       Case{r0, "record 0 at byte offset 12288 (bad record header"}}) {
    Fill();
    Flip(c.offset);
    const Bytes damaged = ReadBytes(path_);
    EXPECT_TRUE(Contains(OpenError(), c.what)) << c.offset << ": " << OpenError();
    EXPECT_TRUE(Contains(OpenError(PlaceDatabase::Access::kAppend), c.what));
    EXPECT_EQ(ReadBytes(path_), damaged);  // nothing truncated or repaired
  }
  // The last record cut short, or gone: the commit says it exists.
  Fill();
  Truncate(Size() - 1);
  EXPECT_TRUE(Contains(OpenError(), "truncated: the last commit covers 3 places")) << OpenError();
  Truncate(r2);
  EXPECT_TRUE(Contains(OpenError(), "truncated")) << OpenError();
  EXPECT_EQ(Size(), r2);
  // Both commit slots damaged; the header damaged; not a database at all.
  Fill();
  Flip(kSlot0 + 20);
  Flip(kSlot1 + 20);
  EXPECT_TRUE(Contains(OpenError(), "both commit slots are damaged")) << OpenError();
  Fill();
  Flip(13);
  EXPECT_TRUE(Contains(OpenError(), "corrupt")) << OpenError();
  Fill();
  Flip(0);
  EXPECT_TRUE(Contains(OpenError(), "bad magic")) << OpenError();
  Fill();
  Flip(8);
  EXPECT_TRUE(Contains(OpenError(), "version")) << OpenError();
  Fill();
  Truncate(20);
  OpenError();
  Truncate(0);
  OpenError();
  EXPECT_THROW(PlaceDatabase::Open((dir_ / "missing.lvdb").string()), IoError);
  EXPECT_THROW(PlaceDatabase::Open(dir_.string()), IoError);
  EXPECT_THROW(PlaceDatabase::Open(dir_.string(), PlaceDatabase::Access::kAppend), IoError);
}

TEST_F(PlaceDatabaseTest, OldFormatIsReadWithAWarningAndUpgradedByTheNextAdd) {
  const Bytes old =
      Version1Bytes("test-desc", {"x.png", "y.png", "z.png"}, {Row(1, 0, 0), Row(0, 1, 0), Row(0, 0, 1)});
  WriteBytes(path_, old);
  {
    PlaceDatabase db = PlaceDatabase::Open(path_);
    EXPECT_EQ(db.format_version(), 1);
    EXPECT_EQ(db.descriptor_name(), "test-desc");
    EXPECT_TRUE(HasTheThreePlaces(db));
    EXPECT_EQ(db.size(), 3u);
    ASSERT_EQ(db.warnings().size(), 1u);
    EXPECT_TRUE(Contains(db.warnings()[0], "old format version 1")) << db.warnings()[0];
    EXPECT_EQ(db.Query(Row(0, 1, 0), 1)[0].index, 1);
    EXPECT_EQ(ReadBytes(path_), old);  // reading changes nothing
    db.Add("w.png", Row(1, 1, 0));
    EXPECT_EQ(db.format_version(), 2);
    EXPECT_TRUE(Contains(db.warnings().back(), "upgraded from format version 1 to 2"))
        << db.warnings().back();
    db.Add("v.png", Row(0, 1, 1));
  }
  const PlaceDatabase db = PlaceDatabase::Open(path_);
  EXPECT_EQ(db.format_version(), 2);
  EXPECT_TRUE(HasTheThreePlaces(db));
  ASSERT_EQ(db.size(), 5u);
  EXPECT_EQ(db.label(3), "w.png");
  EXPECT_EQ(db.label(4), "v.png");
  EXPECT_TRUE(db.warnings().empty());
  EXPECT_EQ(Size(), kRecordsStart + 5 * kRecord);
  EXPECT_FALSE(fs::exists(path_ + ".upgrade"));
  EXPECT_FALSE(fs::exists(path_ + ".v1-backup"));  // nothing was dropped, so no backup

  // An old file whose last record is cut (taken for an interrupted add, as
  // before): the upgrade keeps the old file, so none of its bytes is lost.
  Bytes cut = old;
  cut.resize(cut.size() - 10);
  WriteBytes(path_, cut);
  {
    PlaceDatabase db1 = PlaceDatabase::Open(path_, PlaceDatabase::Access::kAppend);
    EXPECT_EQ(db1.size(), 2u);
    EXPECT_EQ(db1.torn_tail_bytes(), kRecord - 10);
    EXPECT_TRUE(AnyContains(db1.warnings(), ".v1-backup"));
    db1.Add("w.png", Row(1, 1, 0));
    EXPECT_TRUE(AnyContains(db1.warnings(), "kept as " + path_ + ".v1-backup"));
  }
  EXPECT_EQ(ReadBytes(path_ + ".v1-backup"), cut);
  const PlaceDatabase up = PlaceDatabase::Open(path_);
  ASSERT_EQ(up.size(), 3u);
  EXPECT_EQ(up.label(1), "y.png");
  EXPECT_EQ(up.label(2), "w.png");
  // A backup already there: the upgrade refuses, and the file is unchanged.
  WriteBytes(path_, cut);
  {
    PlaceDatabase db1 = PlaceDatabase::Open(path_);
    try {
      db1.Add("w.png", Row(1, 1, 0));
      ADD_FAILURE() << "expected an IoError";
    } catch (const IoError& e) {
      EXPECT_EQ(e.path(), path_ + ".v1-backup");
    }
    EXPECT_THROW(db1.Add("w.png", Row(1, 1, 0)), IoError);  // broken until opened again
  }
  EXPECT_EQ(ReadBytes(path_), cut);
  EXPECT_FALSE(fs::exists(path_ + ".upgrade"));
  // Damage before the last record of an old file is still an error.
  Bytes bad = old;
  bad[32 + 9 + 14] ^= 0x5a;
  WriteBytes(path_, bad);
  EXPECT_TRUE(Contains(OpenError(), "corrupt record 0")) << OpenError();
}

TEST_F(PlaceDatabaseTest, ASecondWriterFailsWithAClearErrorAndNeverInterleaves) {
  PlaceDatabase reader;
  {
    PlaceDatabase db = PlaceDatabase::Create(path_, "test-desc", 3, GlobalSimilarity::kCosine);
    db.Add("x.png", Row(1, 0, 0));
    EXPECT_TRUE(Contains(OpenError(PlaceDatabase::Access::kAppend), "locked by another process"));
    reader = PlaceDatabase::Open(path_);  // readers need no lock
    EXPECT_EQ(reader.size(), 1u);
    try {
      reader.Add("y.png", Row(0, 1, 0));
      ADD_FAILURE() << "expected an IoError";
    } catch (const IoError& e) {
      EXPECT_EQ(e.path(), path_);
      EXPECT_TRUE(Contains(e.what(), "locked")) << e.what();
    }
    // Nor is a file being added to replaced under its writer.
    try {
      PlaceDatabase::Create(path_, "other", 3, GlobalSimilarity::kCosine, true);
      ADD_FAILURE() << "expected an IoError";
    } catch (const IoError& e) {
      EXPECT_TRUE(Contains(e.what(), "locked")) << e.what();
    }
    db.Add("z.png", Row(0, 0, 1));
  }
  // The writer is gone, but the reader's view is stale: it may not add.
  try {
    reader.Add("y.png", Row(0, 1, 0));
    ADD_FAILURE() << "expected an IoError";
  } catch (const IoError& e) {
    EXPECT_TRUE(Contains(e.what(), "changed by another process")) << e.what();
  }
  EXPECT_EQ(PlaceDatabase::Open(path_).size(), 2u);
  // Replaced by a new database since it was read: also refused.
  reader = PlaceDatabase::Open(path_);
  PlaceDatabase::Create(path_, "test-desc", 3, GlobalSimilarity::kCosine, true);
  EXPECT_THROW(reader.Add("y.png", Row(0, 1, 0)), IoError);
  EXPECT_EQ(PlaceDatabase::Open(path_).size(), 0u);
  {
    // A locked file renamed over (outside lowvis) or removed: Add refuses
    // rather than write to a file no one will read.
    PlaceDatabase w = PlaceDatabase::Open(path_, PlaceDatabase::Access::kAppend);
    w.Add("x.png", Row(1, 0, 0));
    const std::string other = (dir_ / "other.lvdb").string();
    PlaceDatabase::Create(other, "test-desc", 3, GlobalSimilarity::kCosine);
    fs::rename(other, path_);
    try {
      w.Add("y.png", Row(0, 1, 0));
      ADD_FAILURE() << "expected an IoError";
    } catch (const IoError& e) {
      EXPECT_TRUE(Contains(e.what(), "replaced or removed")) << e.what();
    }
  }
  PlaceDatabase::Create(path_, "test-desc", 3, GlobalSimilarity::kCosine, true);

  // Another process holding the database for adding.
  int ready[2], go[2];
  ASSERT_EQ(::pipe(ready), 0);
  ASSERT_EQ(::pipe(go), 0);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    int code = 0;
    try {
      PlaceDatabase db = PlaceDatabase::Open(path_, PlaceDatabase::Access::kAppend);
      db.Add("child.png", Row(1, 0, 0));
      char c = 'r';
      if (::write(ready[1], &c, 1) != 1 || ::read(go[0], &c, 1) != 1) code = 3;
      db.Add("child2.png", Row(0, 1, 0));
    } catch (...) {
      code = 2;
    }
    ::_exit(code);
  }
  char c = 0;
  ASSERT_EQ(::read(ready[0], &c, 1), 1);
  EXPECT_TRUE(Contains(OpenError(PlaceDatabase::Access::kAppend), "locked by another process"));
  PlaceDatabase mine = PlaceDatabase::Open(path_);
  EXPECT_THROW(mine.Add("parent.png", Row(0, 0, 1)), IoError);
  ASSERT_EQ(::write(go[1], &c, 1), 1);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  for (int fd : {ready[0], ready[1], go[0], go[1]}) ::close(fd);
  PlaceDatabase after = PlaceDatabase::Open(path_, PlaceDatabase::Access::kAppend);
  after.Add("parent.png", Row(0, 0, 1));
  const PlaceDatabase all = PlaceDatabase::Open(path_);
  ASSERT_EQ(all.size(), 3u);
  EXPECT_EQ(all.label(0), "child.png");
  EXPECT_EQ(all.label(1), "child2.png");
  EXPECT_EQ(all.label(2), "parent.png");
}

// A place of the kill loop: cheap to compute, different for every (run, j).
cv::Mat KillRow(int run, int j, int dims) {
  cv::Mat m(1, dims, CV_32F, cv::Scalar(1));
  m.at<float>(0, 0) = static_cast<float>(run);
  m.at<float>(0, 1) = static_cast<float>(j);
  return m;
}
std::string KillLabel(int run, int j) {
  return "run" + std::to_string(run) + "_" + std::to_string(j) + ".png";
}

// `runs` writers, each killed (SIGKILL) after a random delay while adding up
// to `max_adds` places of `dims` dimensions in a loop and reporting every Add
// that returned through a pipe. After each, every place reported (and every
// place seen before) is there, in order, with its descriptor, and at most one
// unreported place (the add in flight) appears.
void KillLoop(const std::string& path, int runs, int dims, int max_adds, int max_delay_us, const char* what) {
  PlaceDatabase::Create(path, "test-desc", dims, GlobalSimilarity::kCosine);
  std::mt19937 rng(20240522);
  std::uniform_int_distribution<int> delay_us(0, max_delay_us);
  std::vector<std::string> labels;  // every place seen so far, in order
  int kills = 0, in_flight_kept = 0, torn = 0, reports = 0;
  const auto start = std::chrono::steady_clock::now();
  for (int run = 0; run < runs; ++run) {
    int pipe_fd[2];
    ASSERT_EQ(::pipe(pipe_fd), 0);
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      ::close(pipe_fd[0]);
      int code = 0;
      try {
        PlaceDatabase db = PlaceDatabase::Open(path, PlaceDatabase::Access::kAppend);
        for (int j = 0; j < max_adds; ++j) {
          db.Add(KillLabel(run, j), KillRow(run, j, dims));
          if (::write(pipe_fd[1], &j, sizeof j) != sizeof j) ::_exit(3);
        }
      } catch (...) {
        code = 2;
      }
      ::_exit(code);
    }
    ::close(pipe_fd[1]);
    std::this_thread::sleep_for(std::chrono::microseconds(delay_us(rng)));
    ::kill(pid, SIGKILL);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFSIGNALED(status) || (WIFEXITED(status) && WEXITSTATUS(status) == 0))
        << "run " << run << ": the writer failed, status " << status;
    kills += WIFSIGNALED(status);
    int reported = 0, j = 0;
    while (::read(pipe_fd[0], &j, sizeof j) == static_cast<ssize_t>(sizeof j)) {
      ASSERT_EQ(j, reported);
      ++reported;
    }
    ::close(pipe_fd[0]);
    reports += reported;

    const PlaceDatabase db = PlaceDatabase::Open(path);
    ASSERT_GE(db.size(), labels.size()) << "run " << run;
    for (size_t i = 0; i < labels.size(); ++i) ASSERT_EQ(db.label(i), labels[i]) << "run " << run;
    const size_t before = labels.size();
    const size_t added = db.size() - before;
    ASSERT_GE(added, static_cast<size_t>(reported)) << "run " << run << ": a reported place was lost";
    ASSERT_LE(added, static_cast<size_t>(reported) + 1) << "run " << run;
    for (size_t k = 0; k < added; ++k) {
      const int jj = static_cast<int>(k);
      ASSERT_EQ(db.label(before + k), KillLabel(run, jj));
      ASSERT_TRUE(SameRow(db.descriptors().row(static_cast<int>(before + k)), KillRow(run, jj, dims)));
      labels.push_back(KillLabel(run, jj));
    }
    in_flight_kept += added > static_cast<size_t>(reported);
    torn += db.torn_tail_bytes() > 0;
  }
  // The last state is a database the next writer appends to cleanly.
  {
    PlaceDatabase db = PlaceDatabase::Open(path, PlaceDatabase::Access::kAppend);
    db.Add("final.png", KillRow(-1, -1, dims));
  }
  const PlaceDatabase db = PlaceDatabase::Open(path);
  ASSERT_EQ(db.size(), labels.size() + 1);
  EXPECT_TRUE(db.warnings().empty());
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::cout << "[ info ] " << what << ": " << runs << " writers, " << kills << " killed; " << reports
            << " places reported, all kept; " << in_flight_kept << " unreported in-flight places kept; "
            << torn << " torn tails; " << seconds << " s\n";
}

TEST_F(PlaceDatabaseTest, AWriterKilledAtRandomNeverLosesAReportedPlace) {
  // An add takes about 1 to 8 ms here (two fdatasyncs).
  KillLoop(path_, 200, 3, 100000, 40000, "small records");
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
  PlaceDatabase empty;
  EXPECT_THROW(empty.Add("a", Row(1, 0, 0)), std::invalid_argument);
  EXPECT_EQ(PlaceDatabase::Open(path_).size(), 0u);
}

}  // namespace
}  // namespace lowvis
