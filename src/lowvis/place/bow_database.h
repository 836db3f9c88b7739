// An inverted-file database of bag-of-words vectors (DBoW2-style): for each
// word the entries that contain it and their weights, so that a query only
// touches the entries sharing a word with it. Scores are Vocabulary::Score
// (L1, in [0, 1]), computed exactly from the inverted lists.
// Thread contract: Query is const and reentrant; Add must not run
// concurrently with anything else.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "lowvis/place/vocabulary.h"

namespace lowvis {

class BowDatabase {
 public:
  explicit BowDatabase(size_t num_words) : inverted_(num_words) {}
  // Adds an entry and returns its id (0, 1, 2, ...). Word ids must be < num_words.
  uint32_t Add(const BowVector& v);
  size_t size() const { return entries_; }
  // The best `max_results` entries by score (descending; ties: lower id first).
  // Entries sharing no word with `v` score 0 and are not returned.
  std::vector<std::pair<uint32_t, double>> Query(const BowVector& v, int max_results) const;

 private:
  std::vector<std::vector<std::pair<uint32_t, float>>> inverted_;  // word -> (entry, weight)
  size_t entries_ = 0;
};

}  // namespace lowvis
