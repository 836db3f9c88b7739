#include "lowvis/place/place_database.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "lowvis/core/error.h"
#include "lowvis/core/file.h"

namespace lowvis {
namespace {

constexpr char kMagic[8] = {'L', 'V', 'P', 'L', 'A', 'C', 'E', '1'};
constexpr uint32_t kVersion = 1;
constexpr char kRecordMagic[4] = {'R', 'E', 'C', '1'};
constexpr uint32_t kMaxLabel = 4096;
constexpr uint32_t kMaxName = 256;
constexpr uint32_t kMaxDims = 1u << 24;

uint64_t Fnv1a(const uint8_t* data, size_t n, uint64_t h = 1469598103934665603ULL) {
  for (size_t i = 0; i < n; ++i) {
    h ^= data[i];
    h *= 1099511628211ULL;
  }
  return h;
}

void PutU32(std::vector<uint8_t>* out, uint32_t v) {
  const size_t at = out->size();
  out->resize(at + 4);
  std::memcpy(out->data() + at, &v, 4);
}
void PutU64(std::vector<uint8_t>* out, uint64_t v) {
  const size_t at = out->size();
  out->resize(at + 8);
  std::memcpy(out->data() + at, &v, 8);
}
void PutBytes(std::vector<uint8_t>* out, const void* p, size_t n) {
  const auto* b = static_cast<const uint8_t*>(p);
  out->insert(out->end(), b, b + n);
}

uint32_t GetU32(const uint8_t* p) {
  uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}
uint64_t GetU64(const uint8_t* p) {
  uint64_t v;
  std::memcpy(&v, p, 8);
  return v;
}

std::vector<uint8_t> HeaderBytes(const std::string& name, int dims, GlobalSimilarity similarity) {
  std::vector<uint8_t> h;
  PutBytes(&h, kMagic, 8);
  PutU32(&h, kVersion);
  PutU32(&h, static_cast<uint32_t>(dims));
  PutU32(&h, static_cast<uint32_t>(similarity));
  PutU32(&h, static_cast<uint32_t>(name.size()));
  PutBytes(&h, name.data(), name.size());
  PutU64(&h, Fnv1a(h.data(), h.size()));
  return h;
}

// Writes all of `data` at the end of the file and fsyncs it; IoError on failure.
void AppendDurably(const std::string& path, uint64_t truncate_to, const std::vector<uint8_t>& data) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CLOEXEC);
  if (fd < 0) throw IoError(path, std::string("cannot open for appending: ") + std::strerror(errno));
  auto fail = [&](const char* what) {
    const int e = errno;
    ::close(fd);
    throw IoError(path, std::string(what) + ": " + std::strerror(e));
  };
  if (::ftruncate(fd, static_cast<off_t>(truncate_to)) != 0) fail("cannot truncate the torn tail");
  if (::lseek(fd, static_cast<off_t>(truncate_to), SEEK_SET) < 0) fail("seek failed");
  size_t done = 0;
  while (done < data.size()) {
    const ssize_t n = ::write(fd, data.data() + done, data.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail("write failed");
    }
    done += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0) fail("fsync failed");
  if (::close(fd) != 0) throw IoError(path, std::string("close failed: ") + std::strerror(errno));
}

}  // namespace

PlaceDatabase PlaceDatabase::Create(const std::string& path, const std::string& descriptor_name, int dims,
                                    GlobalSimilarity similarity, bool overwrite) {
  LOWVIS_CHECK_ARG(dims >= 1 && static_cast<uint32_t>(dims) <= kMaxDims, "dims",
                   "1.." + std::to_string(kMaxDims), dims);
  LOWVIS_CHECK_ARG(!descriptor_name.empty() && descriptor_name.size() <= kMaxName, "descriptor_name",
                   "1.." + std::to_string(kMaxName) + " characters", descriptor_name.size());
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!overwrite && fs::exists(path, ec)) throw IoError(path, "exists (pass overwrite / --force to replace it)");
  const std::vector<uint8_t> header = HeaderBytes(descriptor_name, dims, similarity);
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw IoError(tmp, "cannot open for writing");
    out.write(reinterpret_cast<const char*>(header.data()), static_cast<std::streamsize>(header.size()));
    out.flush();
    if (!out) throw IoError(tmp, "write failed");
  }
  AppendDurably(tmp, header.size(), {});  // fsync the header before the rename
  fs::rename(tmp, path, ec);
  if (ec) throw IoError(path, "cannot rename " + tmp + ": " + ec.message());
  PlaceDatabase db;
  db.path_ = path;
  db.descriptor_name_ = descriptor_name;
  db.dims_ = dims;
  db.similarity_ = similarity;
  db.descriptors_ = cv::Mat(0, dims, CV_32F);
  db.valid_bytes_ = header.size();
  return db;
}

PlaceDatabase PlaceDatabase::Open(const std::string& path) {
  const std::vector<uint8_t> buf = ReadFileBytes(path, "place database");
  const uint8_t* p = buf.data();
  const size_t n = buf.size();
  if (n < 24 || std::memcmp(p, kMagic, 8) != 0) throw IoError(path, "not a lowvis place database (bad magic)");
  const uint32_t version = GetU32(p + 8);
  if (version != kVersion) {
    throw IoError(path, "unsupported place database version " + std::to_string(version) + " (expected " +
                            std::to_string(kVersion) + ")");
  }
  const uint32_t dims = GetU32(p + 12), kind = GetU32(p + 16), name_len = GetU32(p + 20);
  if (dims < 1 || dims > kMaxDims || kind > 1 || name_len < 1 || name_len > kMaxName || 24 + name_len + 8 > n) {
    throw IoError(path, "corrupt place database header");
  }
  if (GetU64(p + 24 + name_len) != Fnv1a(p, 24 + name_len)) throw IoError(path, "header checksum mismatch (corrupt)");
  PlaceDatabase db;
  db.path_ = path;
  db.descriptor_name_.assign(reinterpret_cast<const char*>(p + 24), name_len);
  db.dims_ = static_cast<int>(dims);
  db.similarity_ = static_cast<GlobalSimilarity>(kind);
  size_t at = 24 + name_len + 8;
  std::vector<float> values;
  while (at < n) {
    // A record: magic, label length, dims, label, floats, checksum.
    const size_t left = n - at;
    const bool header_complete = left >= 12;
    const uint32_t label_len = header_complete ? GetU32(p + at + 4) : 0;
    const uint32_t rdims = header_complete ? GetU32(p + at + 8) : 0;
    const bool sane = header_complete && std::memcmp(p + at, kRecordMagic, 4) == 0 && label_len <= kMaxLabel &&
                      rdims == dims;
    const size_t record = 12 + static_cast<size_t>(label_len) + 4 * static_cast<size_t>(rdims) + 8;
    if (!header_complete || (sane && record > left)) {
      db.torn_tail_bytes_ = left;  // an Add interrupted before its write finished
      break;
    }
    const bool valid = sane && GetU64(p + at + record - 8) == Fnv1a(p + at, record - 8);
    if (!valid) {
      if (sane && at + record == n) {  // a torn last write whose length field survived
        db.torn_tail_bytes_ = left;
        break;
      }
      throw IoError(path, "corrupt record " + std::to_string(db.labels_.size()) + " at byte offset " +
                              std::to_string(at) +
                              (sane ? " (checksum mismatch)" : rdims != dims && header_complete
                                                                   ? " (dimension " + std::to_string(rdims) +
                                                                         ", expected " + std::to_string(dims) + ")"
                                                                   : " (bad record header)"));
    }
    db.labels_.emplace_back(reinterpret_cast<const char*>(p + at + 12), label_len);
    const size_t v0 = values.size();
    values.resize(v0 + dims);
    std::memcpy(values.data() + v0, p + at + 12 + label_len, 4 * static_cast<size_t>(dims));
    at += record;
  }
  db.valid_bytes_ = n - db.torn_tail_bytes_;
  db.descriptors_ = cv::Mat(static_cast<int>(db.labels_.size()), db.dims_, CV_32F);
  if (!values.empty()) std::memcpy(db.descriptors_.data, values.data(), values.size() * sizeof(float));
  return db;
}

void PlaceDatabase::Add(const std::string& label, const cv::Mat& descriptor) {
  LOWVIS_CHECK_ARG(!path_.empty(), "database", "one made by Create or Open", "an empty one");
  LOWVIS_CHECK_ARG(descriptor.type() == CV_32F && descriptor.rows == 1 && descriptor.cols == dims_, "descriptor",
                   "one CV_32F row of " + std::to_string(dims_) + " values",
                   std::to_string(descriptor.rows) + "x" + std::to_string(descriptor.cols) + " of type " +
                       std::to_string(descriptor.type()));
  LOWVIS_CHECK_ARG(label.size() <= kMaxLabel && label.find('\0') == std::string::npos, "label",
                   "at most " + std::to_string(kMaxLabel) + " bytes without NUL", label.size());
  const cv::Mat row = descriptor.isContinuous() ? descriptor : descriptor.clone();
  std::vector<uint8_t> rec;
  rec.reserve(20 + label.size() + 4 * static_cast<size_t>(dims_));
  PutBytes(&rec, kRecordMagic, 4);
  PutU32(&rec, static_cast<uint32_t>(label.size()));
  PutU32(&rec, static_cast<uint32_t>(dims_));
  PutBytes(&rec, label.data(), label.size());
  PutBytes(&rec, row.data, 4 * static_cast<size_t>(dims_));
  PutU64(&rec, Fnv1a(rec.data(), rec.size()));
  AppendDurably(path_, valid_bytes_, rec);
  valid_bytes_ += rec.size();
  torn_tail_bytes_ = 0;
  labels_.push_back(label);
  descriptors_.push_back(row);
}

std::vector<PlaceMatch> PlaceDatabase::Query(const cv::Mat& descriptor, int top) const {
  LOWVIS_CHECK_ARG(top >= 0, "top", ">= 0", top);
  std::vector<PlaceMatch> out;
  if (descriptor.empty() || labels_.empty() || top == 0) return out;
  LOWVIS_CHECK_ARG(descriptor.type() == CV_32F && descriptor.rows == 1 && descriptor.cols == dims_, "descriptor",
                   "one CV_32F row of " + std::to_string(dims_) + " values",
                   std::to_string(descriptor.rows) + "x" + std::to_string(descriptor.cols));
  const SimilarityMatrix S = ComputeSimilarity(descriptor, descriptors_, similarity_);
  out.reserve(labels_.size());
  for (int r = 0; r < S.references; ++r) out.push_back({r, S.at(0, r)});
  const auto better = [](const PlaceMatch& a, const PlaceMatch& b) {
    return a.score > b.score || (a.score == b.score && a.index < b.index);
  };
  const size_t k = std::min(out.size(), static_cast<size_t>(top));
  std::partial_sort(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(k), out.end(), better);
  out.resize(k);
  return out;
}

}  // namespace lowvis
