// Metrics of vanishing-point and horizon estimation (METHODS.md §4.6): the
// horizon-line error, its cumulative distribution and AUC, and the angular
// error of VP directions under the optimal assignment.
// Units: pixels with pixel centres at integer coordinates; angles in degrees.
// All functions are pure and reentrant.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

namespace lowvis {

// The horizon error of line `estimated` against `truth` (both a x + b y + c = 0
// in pixels) on an image of `image_size`: the larger of the vertical distances
// between the two lines at the left and right image borders, divided by the
// image height. The borders are x = -0.5 and x = width - 0.5 (pixel-centre
// convention; METHODS §4.6 writes x = 0 and x = W for the same borders).
// +infinity when either line is vertical (b == 0) or not finite.
double HorizonError(const cv::Vec3d& estimated, const cv::Vec3d& truth, cv::Size image_size);

// The empirical cumulative distribution of `errors` as a step curve for
// plotting: points (0, F(0)), then for each sorted finite error e <= max_error
// the points (e, F(e-)) and (e, F(e)), ending with (max_error, F(max_error)).
// F counts every error (non-finite ones never reach 1). Empty input: {(0,0),(max,0)}.
void ErrorCdf(const std::vector<double>& errors, double max_error, std::vector<double>* x,
              std::vector<double>* y);

// Area under the empirical CDF of `errors` over [0, max_error], normalised by
// max_error, in percent: 100/(n max_error) * sum_i max(0, max_error - e_i)
// (the exact integral of the step function). Non-finite errors count as
// failures. 0 for an empty input. Requires max_error > 0.
double ErrorAucPercent(const std::vector<double>& errors, double max_error = 0.25);

// Angle in degrees, in [0, 90], between the undirected directions a and b
// (sign-invariant); 90 when either is zero.
double UndirectedAngleDeg(const cv::Vec3d& a, const cv::Vec3d& b);

// The angular error of each true direction under the assignment of estimated
// directions to true ones (one-to-one) that minimises the sum of errors,
// searched over all permutations (sizes up to 8). A true direction left
// without an estimate has error 90. Returns one error per true direction.
std::vector<double> AssignedDirectionErrorsDeg(const std::vector<cv::Vec3d>& truth,
                                               const std::vector<cv::Vec3d>& estimated);

}  // namespace lowvis
