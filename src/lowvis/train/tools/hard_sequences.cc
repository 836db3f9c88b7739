// Writes HPatches-layout sequences with strong viewpoint changes (the
// training warps of patch_mining.cc at difficulty k/5 for image k+1: in-plane
// rotation, foreshortening and an affine tilt up to MAX_TILT) from held-out
// images, as a validation set for choosing training settings without looking
// at the test sets (graf, HPatches).
// Usage: lowvis_hard_sequences OUT_DIR MAX_TILT IMAGE...
#include <cmath>
#include <filesystem>
#include <iostream>

#include "lowvis/core/image.h"
#include "lowvis/core/rng.h"
#include "lowvis/eval/sequences.h"
#include "lowvis/eval/synthetic.h"

using namespace lowvis;

int main(int argc, char** argv) {
  if (argc < 4) {
    std::cerr << "usage: lowvis_hard_sequences OUT_DIR MAX_TILT IMAGE...\n";
    return 2;
  }
  const std::string out = argv[1];
  const double max_tilt = std::atof(argv[2]);
  SequenceOptions so;
  so.max_perspective = 0.5;
  for (int a = 3; a < argc; ++a) {
    const cv::Mat gray = ToGray8(ReadImage(argv[a]), "image");
    Rng rng(777 + static_cast<uint64_t>(a));
    Sequence seq;
    seq.images.push_back(gray);
    seq.H.push_back(cv::Matx33d::eye());
    for (int k = 1; k < 6; ++k) {
      const double d = 0.2 * k;
      cv::Matx33d H = RandomViewHomography(gray.size(), d, rng, so);
      const double t = std::exp(d * std::log(max_tilt));
      const double phi = rng.Uniform(0, CV_PI);
      const double c = std::cos(phi), s = std::sin(phi), ea = std::sqrt(t), eb = 1.0 / std::sqrt(t);
      const cv::Matx22d A = cv::Matx22d(c, -s, s, c) * cv::Matx22d(eb, 0, 0, ea) * cv::Matx22d(c, s, -s, c);
      const double cx = 0.5 * (gray.cols - 1), cy = 0.5 * (gray.rows - 1);
      const cv::Matx33d T(A(0, 0), A(0, 1), cx - A(0, 0) * cx - A(0, 1) * cy, A(1, 0), A(1, 1),
                          cy - A(1, 0) * cx - A(1, 1) * cy, 0, 0, 1);
      H = T * H;
      cv::Mat view = WarpImage(gray, H, gray.size());
      RandomPhotometricChange(&view, rng, so);
      seq.images.push_back(view);
      seq.H.push_back(H);
    }
    const std::string dir = (std::filesystem::path(out) / std::filesystem::path(argv[a]).stem()).string();
    WriteSequence(dir, seq, true);
    std::cout << dir << "\n";
  }
  return 0;
}
