#include "lowvis/features/learned/learned_tables.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>

#include "lowvis/core/error.h"
#include "lowvis/features/learned/internal/embedded.h"

namespace lowvis {
namespace {

constexpr const char* kMagic = "lowvis-descriptor-table";
constexpr int kVersion = 1;

// Line-oriented tokenizer that strips comments and blank lines and keeps line numbers.
class Lines {
 public:
  Lines(const std::string& text, std::string source) : source_(std::move(source)) {
    std::istringstream in(text);
    std::string line;
    int number = 0;
    while (std::getline(in, line)) {
      ++number;
      const size_t hash = line.find('#');
      if (hash != std::string::npos) line.resize(hash);
      if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
      lines_.push_back({number, line});
    }
  }
  bool Done() const { return next_ >= lines_.size(); }
  // Next line split into tokens.
  std::vector<std::string> Next() {
    if (Done()) Fail(lines_.empty() ? 0 : lines_.back().first, "unexpected end of file");
    current_ = lines_[next_].first;
    std::istringstream in(lines_[next_++].second);
    std::vector<std::string> tokens;
    std::string t;
    while (in >> t) tokens.push_back(t);
    return tokens;
  }
  // Next line as "key value..." with the expected key and token count (including the key).
  std::vector<std::string> Expect(const std::string& key, size_t count) {
    std::vector<std::string> t = Next();
    if (t.empty() || t[0] != key || t.size() != count) {
      Fail(current_, "expected '" + key + "' with " + std::to_string(count - 1) + " value(s)");
    }
    return t;
  }
  [[noreturn]] void Fail(int line, const std::string& what) const {
    throw IoError(source_, (line > 0 ? "line " + std::to_string(line) + ": " : std::string()) + what);
  }
  [[noreturn]] void Fail(const std::string& what) const { Fail(current_, what); }
  long Int(const std::string& s) const {
    char* end = nullptr;
    errno = 0;
    const long v = std::strtol(s.c_str(), &end, 10);
    if (end == s.c_str() || *end != '\0' || errno != 0) Fail("expected an integer, got '" + s + "'");
    return v;
  }
  float Float(const std::string& s) const {
    char* end = nullptr;
    errno = 0;
    const float v = std::strtof(s.c_str(), &end);
    if (end == s.c_str() || *end != '\0' || errno != 0 || !std::isfinite(v)) {
      Fail("expected a finite number, got '" + s + "'");
    }
    return v;
  }

 private:
  std::string source_;
  std::vector<std::pair<int, std::string>> lines_;
  size_t next_ = 0;
  int current_ = 0;
};

struct Header {
  std::string name, kind;
  int bits = 0;
};

Header ReadHeader(Lines& lines) {
  std::vector<std::string> t = lines.Next();
  if (t.size() != 2 || t[0] != kMagic) lines.Fail(std::string("expected '") + kMagic + " 1' first");
  if (lines.Int(t[1]) != kVersion) lines.Fail("unsupported version " + t[1] + " (expected 1)");
  Header h;
  h.name = lines.Expect("name", 2)[1];
  h.kind = lines.Expect("kind", 2)[1];
  if (h.kind != "beblid" && h.kind != "bad" && h.kind != "hashsift") {
    lines.Fail("kind: expected beblid, bad or hashsift, got '" + h.kind + "'");
  }
  const long bits = lines.Int(lines.Expect("bits", 2)[1]);
  if (bits != 256 && bits != 512) lines.Fail("bits: expected 256 or 512, got " + std::to_string(bits));
  h.bits = static_cast<int>(bits);
  return h;
}

void ExpectEnd(Lines& lines) {
  lines.Expect("end", 1);
  if (!lines.Done()) lines.Fail("content after 'end'");
}

std::string FormatFloat(float v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.9g", static_cast<double>(v));
  return buf;
}

}  // namespace

bool IsValidBoxFeature(const BoxFeature& f) {
  const int n = kLearnedPatchSize;
  auto inside = [&](int c) { return c - f.r >= 0 && c + f.r <= n - 1; };
  return f.r >= 1 && f.r <= 7 && inside(f.x1) && inside(f.y1) && inside(f.x2) && inside(f.y2) &&
         std::isfinite(f.threshold);
}

std::string TableKind(const std::string& text, const std::string& source) {
  Lines lines(text, source);
  return ReadHeader(lines).kind;
}

BoxTable ParseBoxTable(const std::string& text, const std::string& source) {
  Lines lines(text, source);
  const Header h = ReadHeader(lines);
  if (h.kind == "hashsift") lines.Fail("kind: expected beblid or bad, got hashsift");
  const long n = lines.Int(lines.Expect("features", 2)[1]);
  if (n != h.bits) lines.Fail("features: expected " + std::to_string(h.bits) + ", got " + std::to_string(n));
  BoxTable table;
  table.name = h.name;
  table.kind = h.kind;
  table.bits = h.bits;
  table.features.reserve(static_cast<size_t>(n));
  for (long k = 0; k < n; ++k) {
    const std::vector<std::string> t = lines.Next();
    if (t.size() != 6) lines.Fail("expected 'x1 y1 x2 y2 r threshold'");
    BoxFeature f;
    f.x1 = static_cast<int>(lines.Int(t[0]));
    f.y1 = static_cast<int>(lines.Int(t[1]));
    f.x2 = static_cast<int>(lines.Int(t[2]));
    f.y2 = static_cast<int>(lines.Int(t[3]));
    f.r = static_cast<int>(lines.Int(t[4]));
    f.threshold = lines.Float(t[5]);
    if (!IsValidBoxFeature(f)) lines.Fail("feature " + std::to_string(k) + ": r must be 1..7 and both boxes inside the 32x32 patch");
    table.features.push_back(f);
  }
  ExpectEnd(lines);
  return table;
}

HashSiftTable ParseHashSiftTable(const std::string& text, const std::string& source) {
  Lines lines(text, source);
  const Header h = ReadHeader(lines);
  if (h.kind != "hashsift") lines.Fail("kind: expected hashsift, got " + h.kind);
  HashSiftTable table;
  table.name = h.name;
  table.bits = h.bits;
  table.sigma = lines.Float(lines.Expect("sigma", 2)[1]);
  if (table.sigma < 0 || table.sigma > 4) lines.Fail("sigma: expected 0..4");
  const std::vector<std::string> p = lines.Expect("projection", 3);
  if (lines.Int(p[1]) != h.bits || lines.Int(p[2]) != 129) {
    lines.Fail("projection: expected " + std::to_string(h.bits) + " 129");
  }
  table.weights.reserve(static_cast<size_t>(h.bits) * 129);
  for (int k = 0; k < h.bits; ++k) {
    const std::vector<std::string> t = lines.Next();
    if (t.size() != 129) lines.Fail("projection row " + std::to_string(k) + ": expected 129 numbers, got " + std::to_string(t.size()));
    for (const std::string& s : t) table.weights.push_back(lines.Float(s));
  }
  ExpectEnd(lines);
  return table;
}

std::string FormatBoxTable(const BoxTable& table, const std::string& header_comment) {
  std::ostringstream os;
  if (!header_comment.empty()) os << "# " << header_comment << "\n";
  os << kMagic << " " << kVersion << "\nname " << table.name << "\nkind " << table.kind
     << "\nbits " << table.bits << "\nfeatures " << table.features.size() << "\n";
  os << "# x1 y1 x2 y2 r threshold   (bit = mean(box1) - mean(box2) <= threshold)\n";
  for (const BoxFeature& f : table.features) {
    os << f.x1 << " " << f.y1 << " " << f.x2 << " " << f.y2 << " " << f.r << " "
       << FormatFloat(f.threshold) << "\n";
  }
  os << "end\n";
  return os.str();
}

std::string FormatHashSiftTable(const HashSiftTable& table, const std::string& header_comment) {
  std::ostringstream os;
  if (!header_comment.empty()) os << "# " << header_comment << "\n";
  os << kMagic << " " << kVersion << "\nname " << table.name << "\nkind hashsift\nbits "
     << table.bits << "\nsigma " << FormatFloat(table.sigma) << "\nprojection " << table.bits
     << " 129\n";
  for (int k = 0; k < table.bits; ++k) {
    for (int j = 0; j < 129; ++j) {
      os << (j ? " " : "") << FormatFloat(table.weights[static_cast<size_t>(k) * 129 + j]);
    }
    os << "\n";
  }
  os << "end\n";
  return os.str();
}

std::string ReadTextFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path, "cannot open the file");
  std::ostringstream os;
  os << in.rdbuf();
  if (in.bad()) throw IoError(path, "read error");
  return os.str();
}

std::vector<std::string> LearnedDescriptorNames() {
  return {"beblid-256", "beblid-512", "bad-256", "bad-512", "hashsift-256", "hashsift-512"};
}

namespace {

const char* FindEmbedded(const std::string& name) {
  for (int i = 0; i < internal::kEmbeddedTableCount; ++i) {
    if (name == internal::kEmbeddedTables[i].name) return internal::kEmbeddedTables[i].text;
  }
  return nullptr;
}

void CheckKnown(const std::string& name) {
  for (const std::string& n : LearnedDescriptorNames()) {
    if (n == name) return;
  }
  ThrowBadArgument("descriptor table", "beblid-256, beblid-512, bad-256, bad-512, hashsift-256 or hashsift-512", name);
}

const char* RequireEmbedded(const std::string& name) {
  CheckKnown(name);
  const char* text = FindEmbedded(name);
  if (text == nullptr) {
    throw IoError("embedded:" + name,
                  "table not compiled in (train it with scripts/train_descriptors.sh and rebuild)");
  }
  return text;
}

}  // namespace

bool HasEmbeddedTable(const std::string& name) { return FindEmbedded(name) != nullptr; }

const BoxTable& EmbeddedBoxTable(const std::string& name) {
  static std::mutex mutex;
  static std::map<std::string, std::unique_ptr<BoxTable>> cache;
  std::lock_guard<std::mutex> lock(mutex);
  auto it = cache.find(name);
  if (it != cache.end()) return *it->second;
  const char* text = RequireEmbedded(name);
  auto table = std::make_unique<BoxTable>(ParseBoxTable(text, "embedded:" + name));
  if (table->name != name) throw IoError("embedded:" + name, "name field is '" + table->name + "'");
  return *cache.emplace(name, std::move(table)).first->second;
}

const HashSiftTable& EmbeddedHashSiftTable(const std::string& name) {
  static std::mutex mutex;
  static std::map<std::string, std::unique_ptr<HashSiftTable>> cache;
  std::lock_guard<std::mutex> lock(mutex);
  auto it = cache.find(name);
  if (it != cache.end()) return *it->second;
  const char* text = RequireEmbedded(name);
  auto table = std::make_unique<HashSiftTable>(ParseHashSiftTable(text, "embedded:" + name));
  if (table->name != name) throw IoError("embedded:" + name, "name field is '" + table->name + "'");
  return *cache.emplace(name, std::move(table)).first->second;
}

}  // namespace lowvis
