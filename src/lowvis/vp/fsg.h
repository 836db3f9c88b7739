// FSG: fast segment grouping with an a-contrario validator (Suárez, Muñoz,
// Buenaposada, Baumela, "FSG: A statistical approach to line detection via
// fast segments grouping", IROS 2018). Groups collinear line segments into
// full lines: a greedy proposer (length ordering, orientation bins, the
// double-cone search from the endpoint uncertainty, the endpoint-gap measure
// and the overlap rule) proposes a candidate for a group, and a statistical
// validator (the log-NFA of the group) accepts or rejects it.
//
// Units: pixels, pixel centres at integer coordinates (the centre of the
// top-left pixel is (0, 0)); angles in radians.
//
// Thread contract: FsgGrouper owns reusable working buffers, so one instance
// must not be used from two threads at once; separate instances share nothing
// (one per thread is safe). The free functions are pure and reentrant.
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "lowvis/lines/segment.h"

namespace lowvis {

// Every FSG parameter, with the published defaults of the reference code.
struct FsgOptions {
  int orientation_bins = 50;         // N_ORIENTATION_BINS over [-pi/2, pi/2) (normal angle);
                                     // candidates come from the seed's bin and its two neighbours
  int length_bins = 1000;            // N_LENGTH_BINS: bucket sort by length over [0, diagonal]
  double endpoint_error_px = 6.0;    // ENDPOINT_ERROR r: radius of the endpoint uncertainty that
                                     // opens the search double cone
  double max_endpoint_gap = 4.0;     // ENDPOINTS_MAX_DISTANCE: max normalised endpoint gap
  double min_seed_fraction = 0.01;   // MIN_SEGMENT_SIZE as a fraction of (W+H)/2: shorter seeds
                                     // stay singleton groups
  bool forbid_overlap = true;        // DO_NOT_MERGE_OVERLAPPING_SEGS
  double max_overlap = 0.2;          // accumulated projected overlap (fraction of the candidate's
                                     // length) above which a candidate is not merged
  double log_epsilon = 0.0;          // accept a candidate if log NFA < log_epsilon (natural log)
  double min_segment_density = 1.0 / 150.0;  // MIN_SEG_DENSITY: number of tests N = W*H*density
  double noise_length_px = 30.0;     // filterSegments: singleton lines shorter than this are noise
  bool length_weighted_fit = true;   // lowvis departure: the group line is fitted to the member
                                     // endpoints weighted by member length (false: every endpoint
                                     // weighs the same, as the reference code)

  // Throws std::invalid_argument naming the first field out of range.
  void Validate() const;
};

// The grouping of one image's segments. Line i groups the input segments
// members[member_offsets[i] .. member_offsets[i+1]) (indices into the input,
// each input segment in exactly one line, in the order they were merged; the
// seed first). Flat arrays: no allocation per line.
struct FsgResult {
  Segments lines;                    // one full line (base segment) per group
  std::vector<int> member_offsets;   // lines.size() + 1 offsets into members
  std::vector<int> members;          // input segment indices
  std::vector<uint8_t> noise;        // 1 for a singleton line shorter than noise_length_px
                                     // (or of zero length), else 0

  int size() const { return static_cast<int>(lines.size()); }
  // Number of segments grouped in line i.
  int MemberCount(int i) const { return member_offsets[i + 1] - member_offsets[i]; }
  // Pointer to the first member index of line i (MemberCount(i) entries).
  const int* Members(int i) const { return members.data() + member_offsets[i]; }
};

// Probability, under the a-contrario background model, that a segment of
// length `l` whose centre falls uniformly inside a strip of width `rho` (and
// whose orientation is uniform on [0, pi)) lies entirely inside the strip:
//   p(rho, l) = (1/rho) * Integral_{-rho/2}^{rho/2} (2/pi) asin(min(1, (rho - 2|c|)/l)) dc
//             = (2 / (pi rho)) * Integral_0^rho asin(min(1, u/l)) du
//             = 1 - 2l/(pi rho)                                          if l <= rho
//             = (2 / (pi rho)) (rho asin(rho/l) + sqrt(l^2 - rho^2) - l)  if l >  rho.
// A dimensionless probability in [0, 1] (unlike the reference code, whose
// integral is not divided by the width). Returns 1 for l <= 0 and 0 for rho <= 0.
double FsgSegmentInStripProbability(double rho, double l);

// The log NFA (natural log) of a group of `count` segments whose endpoints
// `x0[i], y0[i], x1[i], y1[i]` lie in an image of `width` x `height` pixels:
//   log NFA = log C(N, k) + k log(rho L / (W H)) + sum_i log p(rho, l_i),
// with N = W*H*min_segment_density tests, (L, rho) the length and width of
// the rectangle fitted to all endpoints (direction: the mean of the member
// directions weighted by sqrt(length)). A zero-width rectangle gives -inf
// (always meaningful). Requires count >= 1.
double FsgGroupLogNfa(const Segment* segments, const int* indices, int count, int width,
                      int height, double min_segment_density = 1.0 / 150.0);

// Orientation bin, in [0, bins), of a line direction angle (radians, any finite
// value; taken modulo pi into [-pi/2, pi/2)) among `bins` equal bins. An angle
// that maps or rounds to +pi/2 is bin 0 (the bins are circular); a non-finite
// angle is bin 0 too.
int FsgOrientationBin(double angle, int bins);

// Groups segments into full lines.
class FsgGrouper {
 public:
  explicit FsgGrouper(const FsgOptions& options = FsgOptions());

  // Groups `segments` of an image of size `image_size` (used for the number of
  // tests, the length bins and the minimum seed length) into *result (cleared
  // first). Guards: an empty input gives an empty result; zero-length and
  // non-finite segments become singleton noise lines and are never merged;
  // segments longer than the image diagonal go to the last length bin; an
  // orientation that rounds to +pi/2 falls into bin 0 (the bins are circular).
  // The output is deterministic: ties are broken by input index.
  void Group(const Segments& segments, cv::Size image_size, FsgResult* result);

  const FsgOptions& options() const { return options_; }

 private:
  FsgOptions options_;
  // Working buffers, reused between calls.
  std::vector<float> length_, nx_, ny_, mx_, my_;
  std::vector<int> bin_, order_, counts_, bin_start_, bin_items_, group_, candidates_;
  std::vector<uint8_t> used_;
  std::vector<double> log_comb_;
};

}  // namespace lowvis
