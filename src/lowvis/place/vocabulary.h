// A vocabulary tree of binary words (Nistér & Stewénius 2006; the DBoW2
// design of Gálvez-López & Tardós 2012) over any binary descriptor (ORB,
// BRIEF, BAD, ...): hierarchical k-means with k-means++ (D^2) seeding, Hamming
// distance, per-bit majority centroids and an iteration cap; TF-IDF weights;
// L1 scoring. Transform also fills the direct index (the features under each
// node `direct_level` levels above the leaves), used for guided matching.
//
// File format (little-endian; see Save): magic "LVVOCAB1", version, k,
// levels, descriptor bytes, node and word counts, the node table, the node
// descriptors, and a 64-bit checksum of everything before it (FNV-1a's step
// over 64-bit words in four lanes; version 2). Load
// maps the file as one block and validates every field; a missing,
// truncated or corrupt file is an IoError naming the path.
//
// Thread contract: a trained or loaded Vocabulary is immutable; Transform and
// Score are const and reentrant.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

namespace lowvis {

// Sparse bag-of-words vector: (word id, weight) sorted by word id, L1-normalised.
using BowVector = std::vector<std::pair<uint32_t, float>>;
// Direct index: (node id, indices of the features under it), sorted by node id.
using FeatureVector = std::vector<std::pair<uint32_t, std::vector<int>>>;

struct VocabularyOptions {
  int k = 10;              // branching factor, 2..255
  int levels = 6;          // depth, 1..8
  int max_iterations = 10; // k-means iterations per node
  uint64_t seed = 1;
};

// Called during training with (nodes done, nodes expected at most).
using VocabularyProgress = std::function<void(size_t, size_t)>;

class Vocabulary {
 public:
  // Trains on the binary descriptors (CV_8U rows, all the same width) of a set
  // of training images; the image grouping gives the IDF weights
  // log(images / images containing the word).
  static Vocabulary Train(const std::vector<cv::Mat>& per_image_descriptors, const VocabularyOptions& options,
                          const VocabularyProgress& progress = nullptr);
  static Vocabulary Load(const std::string& path);
  // Writes via a temporary file and a rename; IoError on failure.
  void Save(const std::string& path) const;

  int k() const { return k_; }
  int levels() const { return levels_; }
  int DescriptorBytes() const { return bytes_; }
  size_t NumWords() const { return num_words_; }
  size_t NumNodes() const { return num_nodes_; }

  // The word of one descriptor row (a pointer to DescriptorBytes() bytes).
  uint32_t WordOf(const uint8_t* descriptor, uint32_t* node_at_direct_level = nullptr, int direct_level = 0) const;
  // BoW vector (TF-IDF, L1-normalised) of a set of descriptors; `features`
  // (optional) receives the direct index at `direct_level` levels above the
  // leaves. Empty descriptors give empty vectors.
  void Transform(const cv::Mat& descriptors, BowVector* bow, FeatureVector* features = nullptr,
                 int direct_level = 4) const;
  // DBoW2's L1 score in [0, 1]: 1 - 0.5 |a - b|_1 for L1-normalised vectors.
  static double Score(const BowVector& a, const BowVector& b);

  // IDF weight of a word.
  float WordWeight(uint32_t word) const;

 private:
  struct Node {
    uint32_t first_child = 0;  // index of the first child (children are contiguous)
    uint32_t num_children = 0;
    int32_t word = -1;         // word id for leaves, -1 otherwise
    float weight = 0;          // IDF for leaves
  };
  // Builds the one-block image of a vocabulary (the file layout minus nothing)
  // from its tables and points the views into it.
  static Vocabulary FromTables(int k, int levels, int bytes, const std::vector<Node>& nodes,
                               const std::vector<uint8_t>& descriptors);
  void Bind();  // sets the views from storage_
  const uint8_t* NodeDescriptor(uint32_t node) const { return descriptors_ + static_cast<size_t>(node) * bytes_; }

  int k_ = 0, levels_ = 0, bytes_ = 0;
  size_t num_words_ = 0, num_nodes_ = 0;
  // The whole vocabulary in one block laid out as the file: header, node
  // table, word -> node table, node descriptors, checksum.
  // Loaded vocabularies map the file read-only (it must not be truncated in
  // place while in use; Save replaces files by rename).
  std::shared_ptr<const uint8_t> storage_;
  size_t storage_bytes_ = 0;
  const Node* nodes_ = nullptr;          // BFS order; node 0 is the root
  const uint32_t* word_nodes_ = nullptr; // word id -> node
  const uint8_t* descriptors_ = nullptr;
  bool word_kernel_ = false;  // whole 64-bit words, aligned: WordOf uses the POPCNT kernel
};

}  // namespace lowvis
