#include "lowvis/vp/vanishing_points.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <opencv2/calib3d.hpp>

#include "lowvis/core/error.h"
#include "lowvis/core/rng.h"

namespace lowvis {
namespace {

constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

cv::Vec3d Normalized(const cv::Vec3d& v) {
  const double n = cv::norm(v);
  return n > 0 ? v / n : v;
}

// Unit homogeneous point with w >= 0 (x >= 0 when w == 0).
cv::Vec3d CanonicalPoint(cv::Vec3d p) {
  p = Normalized(p);
  if (p[2] < 0 || (p[2] == 0 && (p[0] < 0 || (p[0] == 0 && p[1] < 0)))) p = -p;
  return p;
}

// a^2 + b^2 = 1 with b > 0 (a > 0 when b == 0), as GroundTruthHorizon.
bool NormalizeLine(cv::Vec3d* l) {
  const double ab = std::hypot((*l)[0], (*l)[1]);
  if (!(ab > 1e-12 * cv::norm(*l)) || !std::isfinite(ab)) return false;
  *l /= ab;
  if ((*l)[1] < 0 || ((*l)[1] == 0 && (*l)[0] < 0)) *l = -*l;
  return true;
}

// Truncated quadratic cost sum_i w_i min(tau2, min_j (n_i . d_j)^2) for
// `nd` directions (1..3). float SoA, vectorisable.
float Cost(const float* nx, const float* ny, const float* nz, const float* w, int m,
           const float (*d)[3], int nd, float tau2) {
  float cost = 0;
  if (nd == 3) {
    for (int i = 0; i < m; ++i) {
      float e0 = nx[i] * d[0][0] + ny[i] * d[0][1] + nz[i] * d[0][2];
      float e1 = nx[i] * d[1][0] + ny[i] * d[1][1] + nz[i] * d[1][2];
      float e2 = nx[i] * d[2][0] + ny[i] * d[2][1] + nz[i] * d[2][2];
      float e = std::min(e0 * e0, std::min(e1 * e1, e2 * e2));
      cost += w[i] * std::min(e, tau2);
    }
  } else {
    for (int i = 0; i < m; ++i) {
      float e0 = nx[i] * d[0][0] + ny[i] * d[0][1] + nz[i] * d[0][2];
      cost += w[i] * std::min(e0 * e0, tau2);
    }
  }
  return cost;
}

// The direction j of dir[0..2] that the line with normal n supports best
// (smallest |n . dir[j]|, below tau), or -1; *error gets that residual.
int NearestDirection(const cv::Vec3d& n, const cv::Vec3d dir[3], double tau, double* error) {
  int bj = -1;
  double be = tau;
  for (int j = 0; j < 3; ++j) {
    const double e = std::abs(n.dot(dir[j]));
    if (e < be) {
      be = e;
      bj = j;
    }
  }
  *error = be;
  return bj;
}

cv::Matx33d Skew(const cv::Vec3d& v) {
  return cv::Matx33d(0, -v[2], v[1], v[2], 0, -v[0], -v[1], v[0], 0);
}

// Unit eigenvector of the smallest eigenvalue of a symmetric 3x3 matrix.
cv::Vec3d SmallestEigenvector(const cv::Matx33d& m) {
  cv::Matx31d values;
  cv::Matx33d vectors;
  cv::eigen(m, values, vectors);  // descending eigenvalues, eigenvectors as rows
  return Normalized(cv::Vec3d(vectors(2, 0), vectors(2, 1), vectors(2, 2)));
}

int ItersNeeded(double q, double confidence, int max_iterations) {
  if (!(q > 0)) return max_iterations;
  if (q >= 1) return 1;
  const double n = std::log(1 - confidence) / std::log(1 - q);
  return n >= max_iterations ? max_iterations : static_cast<int>(std::ceil(n));
}

// Draws `count` distinct integers of [0, s) into out (s >= count).
void DrawDistinct(Rng& rng, int s, int count, int* out) {
  for (int k = 0; k < count; ++k) {
    int v;
    bool again;
    do {
      v = rng.UniformInt(0, s - 1);
      again = false;
      for (int t = 0; t < k; ++t) again |= out[t] == v;
    } while (again);
    out[k] = v;
  }
}

}  // namespace

void VpOptions::Validate() const {
  LOWVIS_CHECK_ARG(min_line_length_px >= 0 && std::isfinite(min_line_length_px),
                   "min_line_length_px", ">= 0", min_line_length_px);
  LOWVIS_CHECK_ARG(max_lines >= 3, "max_lines", ">= 3", max_lines);
  LOWVIS_CHECK_ARG(sample_lines >= 3, "sample_lines", ">= 3", sample_lines);
  LOWVIS_CHECK_ARG(inlier_threshold_deg > 0 && inlier_threshold_deg < 45, "inlier_threshold_deg",
                   "in (0, 45)", inlier_threshold_deg);
  LOWVIS_CHECK_ARG(min_iterations >= 1, "min_iterations", ">= 1", min_iterations);
  LOWVIS_CHECK_ARG(max_iterations >= min_iterations, "max_iterations", ">= min_iterations",
                   max_iterations);
  LOWVIS_CHECK_ARG(confidence > 0 && confidence < 1, "confidence", "in (0, 1)", confidence);
  LOWVIS_CHECK_ARG(refine_rounds >= 0 && refine_rounds <= 100, "refine_rounds", "in [0, 100]",
                   refine_rounds);
  LOWVIS_CHECK_ARG(label_threshold_deg > 0 && label_threshold_deg < 90, "label_threshold_deg",
                   "in (0, 90)", label_threshold_deg);
  LOWVIS_CHECK_ARG(max_vps >= 1 && max_vps <= 16, "max_vps", "in [1, 16]", max_vps);
  LOWVIS_CHECK_ARG(min_vp_lines >= 2, "min_vp_lines", ">= 2", min_vp_lines);
  LOWVIS_CHECK_ARG(min_vp_separation_deg >= 0 && min_vp_separation_deg < 90,
                   "min_vp_separation_deg", "in [0, 90)", min_vp_separation_deg);
}

std::string ToString(VpStatus status) {
  switch (status) {
    case VpStatus::kOk: return "ok";
    case VpStatus::kTooFewLines: return "too_few_lines";
    case VpStatus::kNoConsensus: return "no_consensus";
  }
  return "unknown";
}

void LabelSegments(const Segments& segments, const std::vector<VanishingPoint>& vps,
                   double threshold_deg, std::vector<int>* labels) {
  LOWVIS_CHECK_ARG(labels != nullptr, "labels", "non-null", "nullptr");
  labels->assign(segments.size(), -1);
  const double tan_thr = std::tan(threshold_deg * kDegToRad);
  for (size_t i = 0; i < segments.size(); ++i) {
    const Segment& s = segments[i];
    const double dx = double{s.x1} - s.x0, dy = double{s.y1} - s.y0;
    const double mx = 0.5 * (double{s.x0} + s.x1), my = 0.5 * (double{s.y0} + s.y1);
    if (!(dx * dx + dy * dy > 0)) continue;
    double best = std::numeric_limits<double>::infinity();
    for (size_t j = 0; j < vps.size(); ++j) {
      const cv::Vec3d& p = vps[j].point;
      const double vx = p[0] - p[2] * mx, vy = p[1] - p[2] * my;
      const double cross = std::abs(dx * vy - dy * vx), dot = std::abs(dx * vx + dy * vy);
      if (!(cross <= tan_thr * dot)) continue;
      const double t = cross / dot;
      if (t < best) {
        best = t;
        (*labels)[i] = static_cast<int>(j);
      }
    }
  }
}

VpEstimator::VpEstimator(const VpOptions& options) : options_(options) { options_.Validate(); }

int VpEstimator::SelectLines(const Segments& lines, const PinholeCamera& cam) {
  order_.clear();
  const double min_len = options_.min_line_length_px;
  for (int i = 0; i < static_cast<int>(lines.size()); ++i) {
    const Segment& s = lines[i];
    const float l = s.Length();
    if (std::isfinite(l) && l >= min_len && l > 0) order_.push_back(i);
  }
  std::sort(order_.begin(), order_.end(), [&](int a, int b) {
    const float la = lines[a].Length(), lb = lines[b].Length();
    return la != lb ? la > lb : a < b;
  });
  const int m = std::min(static_cast<int>(order_.size()), options_.max_lines);
  index_.assign(order_.begin(), order_.begin() + m);
  nx_.resize(m);
  ny_.resize(m);
  nz_.resize(m);
  w_.resize(m);
  for (int k = 0; k < m; ++k) {
    const Segment& s = lines[index_[k]];
    const cv::Vec3d q0((s.x0 - cam.cx) / cam.fx, (s.y0 - cam.cy) / cam.fy, 1.0);
    const cv::Vec3d q1((s.x1 - cam.cx) / cam.fx, (s.y1 - cam.cy) / cam.fy, 1.0);
    const cv::Vec3d n = Normalized(q0.cross(q1));
    nx_[k] = static_cast<float>(n[0]);
    ny_[k] = static_cast<float>(n[1]);
    nz_[k] = static_cast<float>(n[2]);
    w_[k] = s.Length();
  }
  assign_.assign(m, -1);
  return m;
}

void VpEstimator::FillPool(const Segments* hypotheses, const PinholeCamera& cam, int m) {
  px_.clear();
  py_.clear();
  pz_.clear();
  if (hypotheses == nullptr) {
    const int S = std::min(m, options_.sample_lines);
    px_.assign(nx_.begin(), nx_.begin() + S);
    py_.assign(ny_.begin(), ny_.begin() + S);
    pz_.assign(nz_.begin(), nz_.begin() + S);
    return;
  }
  pool_order_.clear();
  for (int i = 0; i < static_cast<int>(hypotheses->size()); ++i) {
    const float l = (*hypotheses)[i].Length();
    if (std::isfinite(l) && l >= options_.min_line_length_px && l > 0) pool_order_.push_back(i);
  }
  std::sort(pool_order_.begin(), pool_order_.end(), [&](int a, int b) {
    const float la = (*hypotheses)[a].Length(), lb = (*hypotheses)[b].Length();
    return la != lb ? la > lb : a < b;
  });
  const int S = std::min(static_cast<int>(pool_order_.size()), options_.sample_lines);
  for (int k = 0; k < S; ++k) {
    const Segment& s = (*hypotheses)[pool_order_[k]];
    const cv::Vec3d q0((s.x0 - cam.cx) / cam.fx, (s.y0 - cam.cy) / cam.fy, 1.0);
    const cv::Vec3d q1((s.x1 - cam.cx) / cam.fx, (s.y1 - cam.cy) / cam.fy, 1.0);
    const cv::Vec3d n = Normalized(q0.cross(q1));
    px_.push_back(static_cast<float>(n[0]));
    py_.push_back(static_cast<float>(n[1]));
    pz_.push_back(static_cast<float>(n[2]));
  }
}

void VpEstimator::EstimateCalibrated(const Segments& lines, cv::Size image_size,
                                     const PinholeCamera& camera, VpResult* result,
                                     const Segments* hypothesis_lines) {
  LOWVIS_CHECK_ARG(result != nullptr, "result", "non-null", "nullptr");
  LOWVIS_CHECK_ARG(camera.fx > 0 && camera.fy > 0 && std::isfinite(camera.fx) &&
                       std::isfinite(camera.fy) && std::isfinite(camera.cx) &&
                       std::isfinite(camera.cy),
                   "camera", "positive finite focal lengths and a finite principal point",
                   std::to_string(camera.fx) + "," + std::to_string(camera.fy));
  LOWVIS_CHECK_ARG(image_size.width >= 0 && image_size.height >= 0, "image_size", "non-negative",
                   image_size);
  *result = VpResult();
  result->calibrated = true;
  const int m = SelectLines(lines, camera);
  if (m < 3) {
    result->status = VpStatus::kTooFewLines;
    result->labels.assign(lines.size(), -1);
    return;
  }
  FillPool(hypothesis_lines, camera, m);
  const int S = static_cast<int>(px_.size());
  const double tau = std::sin(options_.inlier_threshold_deg * kDegToRad);
  const float tau2 = static_cast<float>(tau * tau);
  Rng rng(options_.seed);
  float best_cost = std::numeric_limits<float>::infinity();
  cv::Vec3d best[3];
  int needed = options_.max_iterations;
  const auto n_at = [&](int k) { return cv::Vec3d(nx_[k], ny_[k], nz_[k]); };
  const auto p_at = [&](int k) { return cv::Vec3d(px_[k], py_[k], pz_[k]); };
  if (S < 3) {
    result->status = VpStatus::kTooFewLines;
    result->labels.assign(lines.size(), -1);
    return;
  }
  for (int it = 0; it < options_.max_iterations; ++it) {
    if (it >= options_.min_iterations && it >= needed) break;
    int s[3];
    DrawDistinct(rng, S, 3, s);
    const cv::Vec3d d1 = p_at(s[0]).cross(p_at(s[1]));
    const double n1 = cv::norm(d1);
    if (!(n1 > 1e-6)) continue;
    const cv::Vec3d u1 = d1 / n1;
    const cv::Vec3d d2 = u1.cross(p_at(s[2]));
    const double n2 = cv::norm(d2);
    if (!(n2 > 1e-6)) continue;
    const cv::Vec3d u2 = d2 / n2;
    const cv::Vec3d u3 = u1.cross(u2);
    const float d[3][3] = {
        {static_cast<float>(u1[0]), static_cast<float>(u1[1]), static_cast<float>(u1[2])},
        {static_cast<float>(u2[0]), static_cast<float>(u2[1]), static_cast<float>(u2[2])},
        {static_cast<float>(u3[0]), static_cast<float>(u3[1]), static_cast<float>(u3[2])}};
    const float cost = Cost(nx_.data(), ny_.data(), nz_.data(), w_.data(), m, d, 3, tau2);
    if (cost < best_cost) {
      best_cost = cost;
      best[0] = u1;
      best[1] = u2;
      best[2] = u3;
      // Early termination: fraction f_j of the sample pool on each VP; a good
      // sample has its first two lines on one VP and the third on another.
      int counts[3] = {0, 0, 0};
      for (int k = 0; k < S; ++k) {
        int bj = -1;
        float be = tau2;
        for (int j = 0; j < 3; ++j) {
          const float e = px_[k] * d[j][0] + py_[k] * d[j][1] + pz_[k] * d[j][2];
          if (e * e < be) {
            be = e * e;
            bj = j;
          }
        }
        if (bj >= 0) ++counts[bj];
      }
      double q = 0;
      for (int j = 0; j < 3; ++j) {
        const double fj = counts[j] / static_cast<double>(S);
        double others = 0;
        for (int t = 0; t < 3; ++t) {
          if (t != j) others += counts[t] / static_cast<double>(S);
        }
        q += fj * fj * others;
      }
      needed = ItersNeeded(q, options_.confidence, options_.max_iterations);
    }
  }
  if (!std::isfinite(best_cost)) {
    result->status = VpStatus::kNoConsensus;
    result->labels.assign(lines.size(), -1);
    return;
  }

  // Weighted least squares over the rotation, alternating with the assignment.
  cv::Vec3d dir[3] = {best[0], best[1], best[2]};
  for (int round = 0; round < options_.refine_rounds; ++round) {
    cv::Matx33d M[3] = {cv::Matx33d::zeros(), cv::Matx33d::zeros(), cv::Matx33d::zeros()};
    for (int k = 0; k < m; ++k) {
      const cv::Vec3d n = n_at(k);
      double be = 0;
      const int bj = NearestDirection(n, dir, tau, &be);
      if (bj < 0) continue;
      const double t = 1 - (be / tau) * (be / tau);
      M[bj] += (w_[k] * t * t) * (n * n.t());
    }
    for (int gn = 0; gn < 2; ++gn) {
      cv::Matx33d H = cv::Matx33d::eye() * 1e-9;
      cv::Vec3d g(0, 0, 0);
      double scale = 0;
      for (int j = 0; j < 3; ++j) {
        const cv::Matx33d A = Skew(dir[j]);
        H += A.t() * M[j] * A;
        g += A.t() * (M[j] * dir[j]);
        scale += cv::trace(M[j]);
      }
      H += cv::Matx33d::eye() * (1e-9 * scale);
      cv::Vec3d omega;
      if (!cv::solve(H, g, omega, cv::DECOMP_SVD)) break;
      if (!std::isfinite(omega[0] + omega[1] + omega[2])) break;
      cv::Matx33d R;
      cv::Rodrigues(omega, R);
      for (int j = 0; j < 3; ++j) dir[j] = Normalized(R * dir[j]);
      if (cv::norm(omega) < 1e-9) break;
    }
  }

  // Final assignment and output.
  double support[3] = {0, 0, 0};
  int count[3] = {0, 0, 0};
  for (int k = 0; k < m; ++k) {
    double be = 0;
    const int bj = NearestDirection(n_at(k), dir, tau, &be);
    if (bj >= 0) {
      support[bj] += w_[k];
      ++count[bj];
    }
  }
  int perm[3] = {0, 1, 2};
  std::stable_sort(perm, perm + 3, [&](int a, int b) { return support[a] > support[b]; });
  const cv::Matx33d K(camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
  for (int t = 0; t < 3; ++t) {
    const int j = perm[t];
    VanishingPoint vp;
    cv::Vec3d d = dir[j];
    if (d[2] < 0 || (d[2] == 0 && (d[0] < 0 || (d[0] == 0 && d[1] < 0)))) d = -d;
    vp.direction = d;
    vp.point = CanonicalPoint(K * d);
    vp.support = support[j];
    vp.lines = count[j];
    result->vps.push_back(vp);
  }
  int zenith = 0;
  for (int j = 1; j < 3; ++j) {  // the most vertical direction
    if (std::abs(result->vps[j].direction[1]) > std::abs(result->vps[zenith].direction[1])) zenith = j;
  }
  result->zenith = zenith;
  cv::Vec3d horizon(0, 0, 0);
  bool have = false;
  if (options_.horizon_from_free_vps) {
    // The line through the two horizontal VPs, each refined by weighted least
    // squares without the orthogonality constraint.
    cv::Vec3d h[2];
    int nh = 0;
    for (int t = 0; t < 3; ++t) {
      if (t == zenith) continue;
      cv::Vec3d v = result->vps[t].direction;
      for (int round = 0; round < 2; ++round) {
        cv::Matx33d M = cv::Matx33d::zeros();
        int inl = 0;
        for (int k = 0; k < m; ++k) {
          const cv::Vec3d n = n_at(k);
          const double e = std::abs(n.dot(v));
          if (e >= tau) continue;
          // Only lines that this VP explains best.
          bool closest = true;
          for (int u = 0; u < 3; ++u) {
            if (u != t && std::abs(n.dot(result->vps[u].direction)) < e) closest = false;
          }
          if (!closest) continue;
          const double tw = 1 - (e / tau) * (e / tau);
          M += (w_[k] * tw * tw) * (n * n.t());
          ++inl;
        }
        if (inl < 3) break;
        v = SmallestEigenvector(M);
      }
      h[nh++] = K * v;
    }
    horizon = Normalized(h[0]).cross(Normalized(h[1]));
    have = NormalizeLine(&horizon);
  }
  if (!have) {
    // Vanishing line of the vertical direction: l = K^-T d.
    const cv::Vec3d dz = result->vps[zenith].direction;
    horizon = cv::Vec3d(dz[0] / camera.fx, dz[1] / camera.fy,
                        dz[2] - camera.cx * dz[0] / camera.fx - camera.cy * dz[1] / camera.fy);
    have = NormalizeLine(&horizon);
  }
  result->has_horizon = have;
  if (result->has_horizon) result->horizon = horizon;
  result->status = VpStatus::kOk;
  LabelSegments(lines, result->vps, options_.label_threshold_deg, &result->labels);
}

double VpEstimator::ImageAngleCost(const Segments& lines, const std::vector<VanishingPoint>& vps) const {
  const double t = options_.inlier_threshold_deg * kDegToRad;
  double cost = 0;
  for (int k : index_) {
    const Segment& s = lines[k];
    const double dx = double{s.x1} - s.x0, dy = double{s.y1} - s.y0;
    const double mx = 0.5 * (double{s.x0} + s.x1), my = 0.5 * (double{s.y0} + s.y1);
    double best = t;
    for (const VanishingPoint& vp : vps) {
      const cv::Vec3d& p = vp.point;
      const double vx = p[0] - p[2] * mx, vy = p[1] - p[2] * my;
      best = std::min(best, std::atan2(std::abs(dx * vy - dy * vx), std::abs(dx * vx + dy * vy)));
    }
    cost += std::hypot(dx, dy) * best * best;
  }
  return cost;
}

void VpEstimator::EstimateUncalibrated(const Segments& lines, cv::Size image_size,
                                       VpResult* result, const Segments* hypothesis_lines) {
  LOWVIS_CHECK_ARG(result != nullptr, "result", "non-null", "nullptr");
  LOWVIS_CHECK_ARG(image_size.width >= 0 && image_size.height >= 0, "image_size", "non-negative",
                   image_size);
  SequentialVps(lines, image_size, result, hypothesis_lines);
  if (!options_.self_calibrate || result->status != VpStatus::kOk) return;
  // Focal candidates from pairs of finite VPs assumed orthogonal (principal
  // point at the image centre): f^2 = -(v_i - c) . (v_j - c), plus the nominal one.
  const double f0 = std::max(1, std::max(image_size.width, image_size.height));
  const double cx = 0.5 * (image_size.width - 1), cy = 0.5 * (image_size.height - 1);
  std::vector<std::pair<double, double>> candidates;  // (weight, focal)
  candidates.emplace_back(0.0, f0);
  const int nv = static_cast<int>(result->vps.size());
  for (int i = 0; i < nv; ++i) {
    for (int j = i + 1; j < nv; ++j) {
      const cv::Vec3d& a = result->vps[i].point;
      const cv::Vec3d& b = result->vps[j].point;
      if (!(std::abs(a[2]) > 1e-9 && std::abs(b[2]) > 1e-9)) continue;
      const double f2 = -((a[0] / a[2] - cx) * (b[0] / b[2] - cx) + (a[1] / a[2] - cy) * (b[1] / b[2] - cy));
      if (!(f2 > 0)) continue;
      const double f = std::sqrt(f2);
      if (f < 0.25 * f0 || f > 4 * f0) continue;
      candidates.emplace_back(result->vps[i].support * result->vps[j].support, f);
    }
  }
  std::stable_sort(candidates.begin() + 1, candidates.end(),
                   [](const auto& x, const auto& y) { return x.first > y.first; });
  VpResult best, trial;
  double best_cost = std::numeric_limits<double>::infinity();
  double best_f = 0;
  std::vector<double> tried;
  for (const auto& [weight, f] : candidates) {
    bool near = false;
    for (double g : tried) near |= std::abs(g - f) < 0.03 * f;
    if (near || static_cast<int>(tried.size()) >= options_.max_focal_candidates) continue;
    tried.push_back(f);
    EstimateCalibrated(lines, image_size, PinholeCamera{f, f, cx, cy}, &trial, hypothesis_lines);
    if (trial.status != VpStatus::kOk) continue;
    const double cost = ImageAngleCost(lines, trial.vps);
    if (cost < best_cost) {
      best_cost = cost;
      best = trial;
      best_f = f;
    }
  }
  if (!std::isfinite(best_cost)) return;
  *result = best;
  result->calibrated = false;
  result->focal_estimate = best_f;
  for (VanishingPoint& vp : result->vps) vp.direction = cv::Vec3d(0, 0, 0);
}

void VpEstimator::SequentialVps(const Segments& lines, cv::Size image_size, VpResult* result,
                                const Segments* hypothesis_lines) {
  *result = VpResult();
  result->calibrated = false;
  const double f0 = std::max(1, std::max(image_size.width, image_size.height));
  PinholeCamera cam{f0, f0, 0.5 * (image_size.width - 1), 0.5 * (image_size.height - 1)};
  const int m = SelectLines(lines, cam);
  if (m < 2) {
    result->status = VpStatus::kTooFewLines;
    result->labels.assign(lines.size(), -1);
    return;
  }
  const double tau = std::sin(options_.inlier_threshold_deg * kDegToRad);
  const float tau2 = static_cast<float>(tau * tau);
  const double sep = std::cos(options_.min_vp_separation_deg * kDegToRad);
  Rng rng(options_.seed);
  std::vector<float> alive(w_);  // weight of lines not yet explained, 0 otherwise
  FillPool(hypothesis_lines, cam, m);
  std::vector<uint8_t> pool_alive(px_.size(), 1);
  std::vector<int> pool;
  pool.reserve(px_.size());
  std::vector<cv::Vec3d> dirs;  // VP directions under the nominal camera
  const auto n_at = [&](int k) { return cv::Vec3d(nx_[k], ny_[k], nz_[k]); };
  const auto p_at = [&](int k) { return cv::Vec3d(px_[k], py_[k], pz_[k]); };
  for (int pass = 0; pass < options_.max_vps; ++pass) {
    pool.clear();
    for (int k = 0; k < static_cast<int>(px_.size()); ++k) {
      if (pool_alive[k]) pool.push_back(k);
    }
    const int S = static_cast<int>(pool.size());
    if (S < 2) break;
    float best_cost = std::numeric_limits<float>::infinity();
    cv::Vec3d v_best;
    int needed = options_.max_iterations;
    for (int it = 0; it < options_.max_iterations; ++it) {
      if (it >= options_.min_iterations && it >= needed) break;
      int s[2];
      DrawDistinct(rng, S, 2, s);
      const cv::Vec3d v = p_at(pool[s[0]]).cross(p_at(pool[s[1]]));
      const double nv = cv::norm(v);
      if (!(nv > 1e-6)) continue;
      const cv::Vec3d u = v / nv;
      const float d[1][3] = {
          {static_cast<float>(u[0]), static_cast<float>(u[1]), static_cast<float>(u[2])}};
      const float cost = Cost(nx_.data(), ny_.data(), nz_.data(), alive.data(), m, d, 1, tau2);
      if (cost < best_cost) {
        best_cost = cost;
        v_best = u;
        int inl = 0;
        for (int k : pool) {
          const float e = px_[k] * d[0][0] + py_[k] * d[0][1] + pz_[k] * d[0][2];
          inl += e * e < tau2;
        }
        const double f = inl / static_cast<double>(S);
        needed = ItersNeeded(f * f, options_.confidence, options_.max_iterations);
      }
    }
    if (!std::isfinite(best_cost)) break;
    // Weighted least squares: smallest eigenvector of sum w t^2 n n^T.
    cv::Vec3d v = v_best;
    for (int round = 0; round < options_.refine_rounds; ++round) {
      cv::Matx33d M = cv::Matx33d::zeros();
      int inl = 0;
      for (int k = 0; k < m; ++k) {
        if (!(alive[k] > 0)) continue;
        const cv::Vec3d n = n_at(k);
        const double e = std::abs(n.dot(v));
        if (e >= tau) continue;
        const double t = 1 - (e / tau) * (e / tau);
        M += (w_[k] * t * t) * (n * n.t());
        ++inl;
      }
      if (inl < 2) break;
      v = SmallestEigenvector(M);
    }
    // Take the inliers.
    double support = 0;
    int count = 0;
    for (int k = 0; k < m; ++k) {
      if (!(alive[k] > 0)) continue;
      if (std::abs(n_at(k).dot(v)) < tau) {
        support += w_[k];
        ++count;
        alive[k] = 0;
      }
    }
    for (int k = 0; k < static_cast<int>(px_.size()); ++k) {
      if (std::abs(p_at(k).dot(v)) < tau) pool_alive[k] = 0;
    }
    if (count < options_.min_vp_lines) break;
    bool distinct = true;
    for (const cv::Vec3d& u : dirs) distinct &= std::abs(u.dot(v)) < sep;
    if (!distinct) continue;
    dirs.push_back(v);
    VanishingPoint vp;
    const cv::Vec3d p(cam.fx * v[0] + cam.cx * v[2], cam.fy * v[1] + cam.cy * v[2], v[2]);
    vp.point = CanonicalPoint(p);
    vp.direction = cv::Vec3d(0, 0, 0);
    vp.support = support;
    vp.lines = count;
    result->vps.push_back(vp);
  }
  const int nv = static_cast<int>(result->vps.size());
  if (nv == 0) {
    result->status = VpStatus::kNoConsensus;
    result->labels.assign(lines.size(), -1);
    return;
  }
  result->status = VpStatus::kOk;
  // Zenith: the best-supported near-vertical direction under the nominal camera.
  int zenith = -1;
  for (int j = 0; j < nv; ++j) {
    if (std::abs(dirs[j][1]) > 0.7 &&
        (zenith < 0 || result->vps[j].support > result->vps[zenith].support)) {
      zenith = j;
    }
  }
  result->zenith = zenith;
  // Horizontal VPs: roughly orthogonal to the zenith under the nominal camera,
  // by support; without a zenith, the VPs whose direction is near horizontal.
  std::vector<int> horizontal;
  for (int j = 0; j < nv; ++j) {
    if (j == zenith) continue;
    if (zenith >= 0 ? std::abs(dirs[j].dot(dirs[zenith])) < 0.35 : std::abs(dirs[j][1]) < 0.5) {
      horizontal.push_back(j);
    }
  }
  std::stable_sort(horizontal.begin(), horizontal.end(), [&](int a, int b) {
    return result->vps[a].support > result->vps[b].support;
  });
  cv::Vec3d horizon(0, 0, 0);
  bool ok = false;
  // Unit normal (a, b) of the horizon: the image direction from the centre to
  // the zenith (square pixels, centred principal point).
  double za = 0, zb = 0;
  if (zenith >= 0) {
    const cv::Vec3d& z = result->vps[zenith].point;
    za = z[0] - cam.cx * z[2];
    zb = z[1] - cam.cy * z[2];
    const double ab = std::hypot(za, zb);
    if (ab > 0) {
      za /= ab;
      zb /= ab;
    } else {
      za = zb = 0;
    }
  }
  if (horizontal.size() >= 2 && options_.uncalibrated_horizon_through_vps) {
    cv::Vec3d l = result->vps[horizontal[0]].point.cross(result->vps[horizontal[1]].point);
    if (NormalizeLine(&l)) {
      const double agree = zenith >= 0 && (za != 0 || zb != 0) ? std::abs(l[0] * za + l[1] * zb) : 1.0;
      if (agree > std::cos(15 * kDegToRad)) {
        horizon = l;
        ok = true;
      }
    }
  }
  if (!ok && (za != 0 || zb != 0)) {
    double sum_w = 0, sum_c = 0;
    for (int j : horizontal) {
      const cv::Vec3d& p = result->vps[j].point;
      if (!(std::abs(p[2]) > 1e-9)) continue;
      const double x = p[0] / p[2], y = p[1] / p[2];
      const double r2 = ((x - cam.cx) * (x - cam.cx) + (y - cam.cy) * (y - cam.cy)) / (f0 * f0);
      const double wgt = result->vps[j].support / (1 + r2);
      sum_w += wgt;
      sum_c += wgt * -(za * x + zb * y);
    }
    if (sum_w > 0) {
      horizon = cv::Vec3d(za, zb, sum_c / sum_w);
    } else {
      const cv::Vec3d& d = dirs[zenith];  // nominal-focal vanishing line
      horizon = cv::Vec3d(d[0] / cam.fx, d[1] / cam.fy,
                          d[2] - cam.cx * d[0] / cam.fx - cam.cy * d[1] / cam.fy);
    }
    ok = NormalizeLine(&horizon);
  }
  if (!ok && horizontal.size() >= 2) {
    horizon = result->vps[horizontal[0]].point.cross(result->vps[horizontal[1]].point);
    ok = NormalizeLine(&horizon);
  }
  result->has_horizon = ok;
  if (ok) result->horizon = horizon;
  LabelSegments(lines, result->vps, options_.label_threshold_deg, &result->labels);
}

}  // namespace lowvis
