#include "lowvis/eval/line_metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "lowvis/core/error.h"

namespace lowvis {
namespace {

constexpr double kMinLength = 1e-6;
constexpr double kInf = std::numeric_limits<double>::infinity();

// A segment in double precision with its frame.
struct Line {
  cv::Point2d a, b;  // endpoints
  cv::Point2d u;     // unit direction a -> b
  cv::Point2d mid;   // midpoint
  double length = 0;
};

Line MakeLine(const Segment& s) {
  Line l;
  l.a = cv::Point2d(s.x0, s.y0);
  l.b = cv::Point2d(s.x1, s.y1);
  l.length = cv::norm(l.b - l.a);
  l.u = l.length > 0 ? (l.b - l.a) / l.length : cv::Point2d(0, 0);
  l.mid = 0.5 * (l.a + l.b);
  return l;
}

std::vector<Line> NonDegenerateLines(const std::vector<Segment>& segments) {
  std::vector<Line> lines;
  lines.reserve(segments.size());
  for (const Segment& s : segments) {
    Line l = MakeLine(s);
    if (l.length >= kMinLength) lines.push_back(l);
  }
  return lines;
}

// Coordinate of p along l's axis (0 at l.a).
double Along(const Line& l, const cv::Point2d& p) { return (p - l.a).dot(l.u); }

// Distance from p to l's infinite line.
double Across(const Line& l, const cv::Point2d& p) {
  const cv::Point2d d = p - l.a;
  return std::abs(d.x * l.u.y - d.y * l.u.x);
}

// Length of the union of [lo, hi] intervals clipped to [0, limit].
double UnionLength(std::vector<std::pair<double, double>>* intervals, double limit) {
  for (auto& iv : *intervals) {
    iv.first = std::max(iv.first, 0.0);
    iv.second = std::min(iv.second, limit);
  }
  std::sort(intervals->begin(), intervals->end());
  double total = 0;
  double cur_lo = 0, cur_hi = -1;
  bool open = false;
  for (const auto& iv : *intervals) {
    if (iv.second <= iv.first) continue;
    if (!open || iv.first > cur_hi) {
      if (open) total += cur_hi - cur_lo;
      cur_lo = iv.first;
      cur_hi = iv.second;
      open = true;
    } else {
      cur_hi = std::max(cur_hi, iv.second);
    }
  }
  if (open) total += cur_hi - cur_lo;
  return total;
}

// Interval of `of`'s endpoints projected onto `onto`'s axis.
std::pair<double, double> Projection(const Line& onto, const Line& of) {
  const double t0 = Along(onto, of.a);
  const double t1 = Along(onto, of.b);
  return {std::min(t0, t1), std::max(t0, t1)};
}

double SafeRatio(double num, double den) { return den > 0 ? num / den : 0.0; }

bool IsSingular(const cv::Matx33d& h) {
  for (double v : h.val) {
    if (!std::isfinite(v)) return true;
  }
  cv::Matx31d w;
  cv::SVD::compute(h, w, cv::SVD::NO_UV);
  return !(w(0) > 0) || w(2) <= 1e-13 * w(0);
}

// Clipped warped copies of the visible segments.
std::vector<Segment> VisibleWarped(const std::vector<Segment>& segments,
                                   const cv::Matx33d& h,
                                   cv::Size target,
                                   double min_fraction,
                                   std::vector<Segment>* visible_originals) {
  std::vector<Segment> warped;
  for (const Segment& s : segments) {
    if (MakeLine(s).length < kMinLength) continue;
    std::optional<Segment> w = WarpSegment(s, h);
    if (!w) continue;
    const double full = MakeLine(*w).length;
    if (full < kMinLength) continue;
    Segment clipped = *w;
    if (!ClipSegmentToRect(&clipped, target)) continue;
    const double visible = MakeLine(clipped).length;
    if (visible < kMinLength || visible < min_fraction * full) continue;
    warped.push_back(clipped);
    visible_originals->push_back(s);
  }
  return warped;
}

// The clipped warped segments mapped back through `h` (the inverse of the warp
// that made them); an original is kept where the mapping fails numerically.
std::vector<Segment> MapBack(const std::vector<Segment>& warped,
                             const cv::Matx33d& h,
                             const std::vector<Segment>& originals) {
  std::vector<Segment> back;
  back.reserve(warped.size());
  for (size_t i = 0; i < warped.size(); ++i) {
    std::optional<Segment> b = WarpSegment(warped[i], h);
    back.push_back(b ? *b : originals[i]);
  }
  return back;
}

// Nearest structural and orthogonal distance of each query to `refs`.
void NearestDistances(const std::vector<Segment>& queries,
                      const std::vector<Segment>& refs,
                      std::vector<double>* structural,
                      std::vector<double>* orthogonal) {
  for (const Segment& q : queries) {
    double best_s = kInf, best_o = kInf;
    for (const Segment& r : refs) {
      best_s = std::min(best_s, StructuralDistance(q, r));
      best_o = std::min(best_o, OrthogonalDistance(q, r));
    }
    structural->push_back(best_s);
    orthogonal->push_back(best_o);
  }
}

// Fraction repeated and mean distance of the repeated ones at `eps`.
void Summarize(const std::vector<double>& nearest, double eps, double* rep, double* le, int* count) {
  int n = 0;
  double sum = 0;
  for (double d : nearest) {
    if (d <= eps) {
      ++n;
      sum += d;
    }
  }
  *count = n;
  *rep = nearest.empty() ? 0.0 : static_cast<double>(n) / static_cast<double>(nearest.size());
  *le = n > 0 ? sum / n : 0.0;
}

// Clips (x0, y0)-(x1, y1) in place to [xmin, xmax] x [ymin, ymax] (Liang-Barsky).
// Returns false, leaving the inputs unchanged, when no part lies inside.
bool ClipToBox(
    double* x0, double* y0, double* x1, double* y1, double xmin, double ymin, double xmax, double ymax) {
  const double dx = *x1 - *x0;
  const double dy = *y1 - *y0;
  const double p[4] = {-dx, dx, -dy, dy};
  const double q[4] = {*x0 - xmin, xmax - *x0, *y0 - ymin, ymax - *y0};
  double t0 = 0, t1 = 1;
  for (int i = 0; i < 4; ++i) {
    if (p[i] == 0) {
      if (q[i] < 0) return false;
      continue;
    }
    const double r = q[i] / p[i];
    if (p[i] < 0) {
      t0 = std::max(t0, r);
    } else {
      t1 = std::min(t1, r);
    }
    if (t0 > t1) return false;
  }
  const double ax = *x0, ay = *y0;
  *x0 = std::clamp(ax + t0 * dx, xmin, xmax);
  *y0 = std::clamp(ay + t0 * dy, ymin, ymax);
  *x1 = std::clamp(ax + t1 * dx, xmin, xmax);
  *y1 = std::clamp(ay + t1 * dy, ymin, ymax);
  return true;
}

}  // namespace

LineDetectionScores ScoreLineDetection(const std::vector<Segment>& detected,
                                       const std::vector<Segment>& gt,
                                       const LineMatchOptions& options) {
  LOWVIS_CHECK_ARG(options.max_center_distance_px >= 0,
                   "options.max_center_distance_px",
                   "a value >= 0",
                   options.max_center_distance_px);
  LOWVIS_CHECK_ARG(options.max_angle_deg >= 0 && options.max_angle_deg <= 90,
                   "options.max_angle_deg",
                   "a value in [0, 90]",
                   options.max_angle_deg);
  LOWVIS_CHECK_ARG(options.min_coverage >= 0 && options.min_coverage <= 1,
                   "options.min_coverage",
                   "a value in [0, 1]",
                   options.min_coverage);

  const std::vector<Line> det = NonDegenerateLines(detected);
  const std::vector<Line> ref = NonDegenerateLines(gt);
  const double max_dist = options.max_center_distance_px + 1e-9;
  const double max_angle = options.max_angle_deg * CV_PI / 180.0 + 1e-12;

  // candidates[g] = detections that are candidates for GT g.
  std::vector<std::vector<int>> candidates(ref.size());
  std::vector<std::vector<int>> candidate_of(det.size());
  for (size_t g = 0; g < ref.size(); ++g) {
    for (size_t d = 0; d < det.size(); ++d) {
      if (Across(ref[g], det[d].mid) > max_dist) continue;
      const double cross = std::abs(det[d].u.x * ref[g].u.y - det[d].u.y * ref[g].u.x);
      const double dot = std::abs(det[d].u.dot(ref[g].u));
      if (std::atan2(cross, dot) > max_angle) continue;
      candidates[g].push_back(static_cast<int>(d));
      candidate_of[d].push_back(static_cast<int>(g));
    }
  }

  LineDetectionScores s;
  double tp = 0;
  std::vector<std::pair<double, double>> intervals;
  for (size_t g = 0; g < ref.size(); ++g) {
    s.gt_length += ref[g].length;
    intervals.clear();
    for (int d : candidates[g]) intervals.push_back(Projection(ref[g], det[d]));
    const double covered = UnionLength(&intervals, ref[g].length);
    if (covered >= options.min_coverage * ref[g].length * (1 - 1e-12)) tp += ref[g].length;
  }
  double covered_detected = 0;
  for (size_t d = 0; d < det.size(); ++d) {
    s.detected_length += det[d].length;
    intervals.clear();
    for (int g : candidate_of[d]) intervals.push_back(Projection(det[d], ref[g]));
    covered_detected += UnionLength(&intervals, det[d].length);
  }

  s.precision = SafeRatio(covered_detected, s.detected_length);
  s.recall = SafeRatio(tp, s.gt_length);
  s.f_score = SafeRatio(2 * s.precision * s.recall, s.precision + s.recall);
  const double fn = s.gt_length - tp;
  const double fp = std::max(0.0, s.detected_length - covered_detected);
  s.iou = SafeRatio(tp, tp + fp + fn);
  return s;
}

LineDetectionScores MeanScores(const std::vector<LineDetectionScores>& per_image) {
  LineDetectionScores m;
  if (per_image.empty()) return m;
  for (const LineDetectionScores& s : per_image) {
    m.precision += s.precision;
    m.recall += s.recall;
    m.f_score += s.f_score;
    m.iou += s.iou;
    m.detected_length += s.detected_length;
    m.gt_length += s.gt_length;
  }
  const auto n = static_cast<double>(per_image.size());
  m.precision /= n;
  m.recall /= n;
  m.f_score /= n;
  m.iou /= n;
  m.detected_length /= n;
  m.gt_length /= n;
  return m;
}

std::optional<Segment> WarpSegment(const Segment& segment, const cv::Matx33d& H) {
  const cv::Vec3d a = H * cv::Vec3d(segment.x0, segment.y0, 1.0);
  const cv::Vec3d b = H * cv::Vec3d(segment.x1, segment.y1, 1.0);
  if (!((a[2] > 0 && b[2] > 0) || (a[2] < 0 && b[2] < 0))) return std::nullopt;
  Segment out = segment;
  out.x0 = static_cast<float>(a[0] / a[2]);
  out.y0 = static_cast<float>(a[1] / a[2]);
  out.x1 = static_cast<float>(b[0] / b[2]);
  out.y1 = static_cast<float>(b[1] / b[2]);
  if (!std::isfinite(out.x0) || !std::isfinite(out.y0) || !std::isfinite(out.x1) || !std::isfinite(out.y1)) {
    return std::nullopt;
  }
  return out;
}

bool ClipSegmentToRect(Segment* segment, cv::Size size) {
  LOWVIS_CHECK_ARG(segment != nullptr, "segment", "a non-null pointer", "nullptr");
  LOWVIS_CHECK_ARG(size.width > 0 && size.height > 0, "size", "a positive width and height", size);
  double x0 = segment->x0, y0 = segment->y0, x1 = segment->x1, y1 = segment->y1;
  if (!ClipToBox(&x0, &y0, &x1, &y1, 0.0, 0.0, size.width - 1.0, size.height - 1.0)) {
    return false;
  }
  segment->x0 = static_cast<float>(x0);
  segment->y0 = static_cast<float>(y0);
  segment->x1 = static_cast<float>(x1);
  segment->y1 = static_cast<float>(y1);
  return true;
}

double StructuralDistance(const Segment& l1, const Segment& l2) {
  const Line a = MakeLine(l1);
  const Line b = MakeLine(l2);
  const double same = cv::norm(a.a - b.a) + cv::norm(a.b - b.b);
  const double swapped = cv::norm(a.a - b.b) + cv::norm(a.b - b.a);
  return 0.5 * std::min(same, swapped);
}

double OrthogonalDistance(const Segment& l1, const Segment& l2) {
  const Line a = MakeLine(l1);
  const Line b = MakeLine(l2);
  if (a.length < kMinLength || b.length < kMinLength) return kInf;
  const Line& shorter = a.length <= b.length ? a : b;
  const Line& longer = a.length <= b.length ? b : a;
  const std::pair<double, double> p = Projection(longer, shorter);
  const double overlap = std::min(p.second, longer.length) - std::max(p.first, 0.0);
  if (overlap < 0.5 * shorter.length) return kInf;
  return 0.25 * (Across(b, a.a) + Across(b, a.b) + Across(a, b.a) + Across(a, b.b));
}

double LengthRepeatability(const std::vector<Segment>& warped1,
                           const std::vector<Segment>& visible2,
                           const std::vector<Segment>& warped2,
                           const std::vector<Segment>& visible1,
                           double eps);

RepeatabilityScores LineRepeatability(const std::vector<Segment>& s1,
                                      cv::Size size1,
                                      const std::vector<Segment>& s2,
                                      cv::Size size2,
                                      const cv::Matx33d& H_1to2,
                                      const RepeatabilityOptions& options) {
  LOWVIS_CHECK_ARG(size1.width > 0 && size1.height > 0, "size1", "a positive width and height", size1);
  LOWVIS_CHECK_ARG(size2.width > 0 && size2.height > 0, "size2", "a positive width and height", size2);
  LOWVIS_CHECK_ARG(!IsSingular(H_1to2), "H_1to2", "a finite non-singular homography", cv::Mat(H_1to2));
  LOWVIS_CHECK_ARG(options.min_visible_fraction >= 0 && options.min_visible_fraction <= 1,
                   "options.min_visible_fraction",
                   "a value in [0, 1]",
                   options.min_visible_fraction);
  for (double eps : options.epsilons) {
    LOWVIS_CHECK_ARG(eps >= 0, "options.epsilons", "values >= 0", eps);
  }

  const cv::Matx33d H_2to1 = H_1to2.inv(cv::DECOMP_SVD);
  std::vector<Segment> visible1, visible2;
  const std::vector<Segment> warped1 =
      VisibleWarped(s1, H_1to2, size2, options.min_visible_fraction, &visible1);
  const std::vector<Segment> warped2 =
      VisibleWarped(s2, H_2to1, size1, options.min_visible_fraction, &visible2);

  // The references of each side are the other side's visible segments
  // clipped to the common area, in this side's target frame: the clipped
  // warped segments mapped back (a homography maps segments to segments), so
  // both sets of a comparison are clipped alike (METHODS 4.5).
  const std::vector<Segment> refs2 = MapBack(warped2, H_1to2, visible2);  // s2, frame 2
  const std::vector<Segment> refs1 = MapBack(warped1, H_2to1, visible1);  // s1, frame 1
  std::vector<double> nearest_s, nearest_o;
  NearestDistances(warped1, refs2, &nearest_s, &nearest_o);
  NearestDistances(warped2, refs1, &nearest_s, &nearest_o);

  RepeatabilityScores r;
  r.epsilons = options.epsilons;
  r.n1_visible = static_cast<int>(warped1.size());
  r.n2_visible = static_cast<int>(warped2.size());
  for (double eps : options.epsilons) {
    double rep = 0, le = 0;
    int count = 0;
    Summarize(nearest_s, eps, &rep, &le, &count);
    r.repeatability_structural.push_back(rep);
    r.localization_error_structural.push_back(le);
    r.num_repeated_structural.push_back(count);
    Summarize(nearest_o, eps, &rep, &le, &count);
    r.repeatability_orthogonal.push_back(rep);
    r.localization_error_orthogonal.push_back(le);
    r.num_repeated_orthogonal.push_back(count);
    r.repeatability_length.push_back(LengthRepeatability(warped1, refs2, warped2, refs1, eps));
  }
  return r;
}

namespace {

// Length of `a` covered by the projections of the segments of `others` that
// lie within 5 degrees and `eps` px (both endpoints) of a's line.
double CoveredLength(const Segment& a, const std::vector<Segment>& others, double eps) {
  const double dx = a.x1 - a.x0, dy = a.y1 - a.y0;
  const double len = std::hypot(dx, dy);
  if (!(len > 0)) return 0;
  const double ux = dx / len, uy = dy / len;
  const double cos_max = std::cos(5.0 * M_PI / 180.0);
  std::vector<std::pair<double, double>> intervals;
  for (const Segment& b : others) {
    const double bx = b.x1 - b.x0, by = b.y1 - b.y0;
    const double bl = std::hypot(bx, by);
    if (!(bl > 0) || std::abs(ux * bx + uy * by) / bl < cos_max) continue;
    const double d0 = std::abs(-uy * (b.x0 - a.x0) + ux * (b.y0 - a.y0));
    const double d1 = std::abs(-uy * (b.x1 - a.x0) + ux * (b.y1 - a.y0));
    if (d0 > eps || d1 > eps) continue;
    double t0 = ux * (b.x0 - a.x0) + uy * (b.y0 - a.y0);
    double t1 = ux * (b.x1 - a.x0) + uy * (b.y1 - a.y0);
    if (t0 > t1) std::swap(t0, t1);
    t0 = std::max(t0, 0.0);
    t1 = std::min(t1, len);
    if (t1 > t0) intervals.emplace_back(t0, t1);
  }
  std::sort(intervals.begin(), intervals.end());
  double covered = 0, start = 0, end = -1;
  for (const auto& [lo, hi] : intervals) {
    if (lo > end) {
      if (end > start) covered += end - start;
      start = lo;
      end = hi;
    } else {
      end = std::max(end, hi);
    }
  }
  if (end > start) covered += end - start;
  return covered;
}

}  // namespace

double LengthRepeatability(const std::vector<Segment>& warped1,
                           const std::vector<Segment>& visible2,
                           const std::vector<Segment>& warped2,
                           const std::vector<Segment>& visible1,
                           double eps) {
  double covered = 0, total = 0;
  for (const Segment& a : warped1) {
    covered += CoveredLength(a, visible2, eps);
    total += a.Length();
  }
  for (const Segment& b : warped2) {
    covered += CoveredLength(b, visible1, eps);
    total += b.Length();
  }
  return total > 0 ? covered / total : 0;
}

RepeatabilityScores MeanRepeatability(const std::vector<RepeatabilityScores>& per_pair) {
  RepeatabilityScores m;
  if (per_pair.empty()) return m;
  m.epsilons = per_pair[0].epsilons;
  const size_t k = m.epsilons.size();
  m.repeatability_structural.assign(k, 0.0);
  m.localization_error_structural.assign(k, 0.0);
  m.repeatability_orthogonal.assign(k, 0.0);
  m.localization_error_orthogonal.assign(k, 0.0);
  m.num_repeated_structural.assign(k, 0);
  m.num_repeated_orthogonal.assign(k, 0);
  m.repeatability_length.assign(k, 0.0);
  std::vector<int> le_pairs_s(k, 0), le_pairs_o(k, 0);
  for (size_t p = 0; p < per_pair.size(); ++p) {
    const RepeatabilityScores& r = per_pair[p];
    LOWVIS_CHECK_ARG(r.epsilons == m.epsilons && r.repeatability_structural.size() == k &&
                         r.localization_error_structural.size() == k &&
                         r.repeatability_orthogonal.size() == k &&
                         r.localization_error_orthogonal.size() == k &&
                         r.num_repeated_structural.size() == k && r.num_repeated_orthogonal.size() == k,
                     "per_pair[" + std::to_string(p) + "]",
                     "the epsilons of per_pair[0] and one value per epsilon",
                     std::to_string(r.epsilons.size()) + " epsilons");
    m.n1_visible += r.n1_visible;
    m.n2_visible += r.n2_visible;
    for (size_t e = 0; e < k; ++e) {
      m.repeatability_structural[e] += r.repeatability_structural[e];
      m.repeatability_orthogonal[e] += r.repeatability_orthogonal[e];
      if (r.repeatability_length.size() == k) m.repeatability_length[e] += r.repeatability_length[e];
      m.num_repeated_structural[e] += r.num_repeated_structural[e];
      m.num_repeated_orthogonal[e] += r.num_repeated_orthogonal[e];
      if (r.num_repeated_structural[e] > 0) {
        m.localization_error_structural[e] += r.localization_error_structural[e];
        ++le_pairs_s[e];
      }
      if (r.num_repeated_orthogonal[e] > 0) {
        m.localization_error_orthogonal[e] += r.localization_error_orthogonal[e];
        ++le_pairs_o[e];
      }
    }
  }
  const auto n = static_cast<double>(per_pair.size());
  for (size_t e = 0; e < k; ++e) {
    m.repeatability_structural[e] /= n;
    m.repeatability_orthogonal[e] /= n;
    m.repeatability_length[e] /= n;
    if (le_pairs_s[e] > 0) m.localization_error_structural[e] /= le_pairs_s[e];
    if (le_pairs_o[e] > 0) m.localization_error_orthogonal[e] /= le_pairs_o[e];
  }
  return m;
}

}  // namespace lowvis
