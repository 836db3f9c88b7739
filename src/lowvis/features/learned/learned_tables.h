// Parameter tables of our learned binary descriptors (BEBLID, BAD, HashSIFT)
// and their text file format. Every shipped table comes from our own training
// (lowvis train, scripts/train_descriptors.sh); none is copied from another
// project.
//
// File format (UTF-8 text, '#' starts a comment, blank lines ignored):
//   lowvis-descriptor-table 1          magic and format version
//   name beblid-256                    registry name
//   kind beblid | bad | hashsift
//   bits 256 | 512
//   box kinds:   features N            then N lines "x1 y1 x2 y2 r threshold"
//   hashsift:    sigma S               blur of the sampled pyramid level / patch (px, 0 = none)
//                projection N 129      then N lines of 129 numbers (bias first)
//   end
// Box coordinates are integer pixel centres of the canonical 32x32 patch
// (0..31); each box of side 2r+1 (r in 1..7) lies inside it. A file is
// validated completely before it is used; errors throw lowvis::IoError naming
// the path (or "embedded:<name>") and the line.
#pragma once

#include <string>
#include <vector>

namespace lowvis {

// Side of the canonical patch of every learned descriptor.
inline constexpr int kLearnedPatchSize = 32;

// One weak learner of BEBLID/BAD: two boxes of side 2r+1 centred at (x1, y1)
// and (x2, y2) of the canonical patch; bit = 1 iff mean(box1) - mean(box2) <= threshold.
struct BoxFeature {
  int x1 = 0, y1 = 0, x2 = 0, y2 = 0;
  int r = 1;
  float threshold = 0;
  bool operator==(const BoxFeature& o) const {
    return x1 == o.x1 && y1 == o.y1 && x2 == o.x2 && y2 == o.y2 && r == o.r &&
           threshold == o.threshold;
  }
};

// True if the feature's boxes lie inside the canonical patch and r is in 1..7.
bool IsValidBoxFeature(const BoxFeature& f);

// A BEBLID or BAD table: `bits` features, feature k gives bit k.
struct BoxTable {
  std::string name;   // e.g. "bad-256"
  std::string kind;   // "beblid" or "bad"
  int bits = 0;       // 256 or 512
  std::vector<BoxFeature> features;
};

// A HashSIFT table: y = W [1; sift], bit k = 1 iff y_k > 0.
struct HashSiftTable {
  std::string name;            // e.g. "hashsift-256"
  int bits = 0;                // 256 or 512
  float sigma = 0.7f;          // Gaussian blur before the histogram (hashsift.h step 2; 0 = none)
  std::vector<float> weights;  // bits x 129, row-major; column 0 is the bias
};

// Parsing and writing. `source` names the file in error messages.
BoxTable ParseBoxTable(const std::string& text, const std::string& source);
HashSiftTable ParseHashSiftTable(const std::string& text, const std::string& source);
std::string FormatBoxTable(const BoxTable& table, const std::string& header_comment = "");
std::string FormatHashSiftTable(const HashSiftTable& table, const std::string& header_comment = "");

// The "kind" of a table file ("beblid", "bad" or "hashsift"); IoError if it has none.
std::string TableKind(const std::string& text, const std::string& source);

// Reads a whole file; IoError if it cannot be read.
std::string ReadTextFile(const std::string& path);

// Tables compiled into the library from data/descriptors/<name>.txt at build
// time. Names: LearnedDescriptorNames(). Throws std::invalid_argument for an
// unknown name and IoError ("embedded:<name>") if the table was not trained
// when the library was built.
const BoxTable& EmbeddedBoxTable(const std::string& name);
const HashSiftTable& EmbeddedHashSiftTable(const std::string& name);

// True if the table `name` was compiled in.
bool HasEmbeddedTable(const std::string& name);

// "beblid-256", "beblid-512", "bad-256", "bad-512", "hashsift-256", "hashsift-512".
std::vector<std::string> LearnedDescriptorNames();

}  // namespace lowvis
