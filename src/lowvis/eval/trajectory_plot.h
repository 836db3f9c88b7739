// PNG figures of a trajectory evaluation (ATE/RPE of trajectory_metrics.h),
// drawn with OpenCV only:
//  - a top view of the aligned estimate over the ground truth, on the two axes
//    of largest extent with equal scale, the estimate coloured by its ATE with a
//    colour bar;
//  - the errors over time: ATE per pose and the RPE translational error.
//
// Thread contract: pure functions of their arguments, reentrant.
#pragma once

#include <opencv2/core.hpp>
#include <string>

#include "lowvis/eval/trajectory_metrics.h"

namespace lowvis {

// The top view (CV_8UC3 BGR, width x height, white background): ground truth
// in grey, the aligned estimate coloured by its per-pose ATE (turbo colour map,
// scale in cm on the right), start marked with a circle, metres on the axes.
// The title is followed by the ATE RMSE and the number of pairs. An empty
// result gives the frame with "no pose pairs". Throws std::invalid_argument
// for width < 300 or height < 200.
cv::Mat RenderTrajectoryTopView(const AteResult& ate,
                                const std::string& title,
                                int width = 900,
                                int height = 700);

// ATE per pose and RPE translational error (in cm) against time (seconds since
// the first pair), as one line plot (plot.h). `rpe_label` names the RPE
// series ("RPE trans., 1 s"). Throws std::invalid_argument for a bad size.
cv::Mat RenderErrorOverTime(const AteResult& ate,
                            const RpeResult& rpe,
                            const std::string& title,
                            const std::string& rpe_label = "RPE translational",
                            int width = 900,
                            int height = 500);

}  // namespace lowvis
