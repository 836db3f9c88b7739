#include "lowvis/place/gist.h"

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "lowvis/core/error.h"
#include "lowvis/core/image.h"

namespace lowvis {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kPrefilterPad = 5;
constexpr double kPrefilterFc = 4.0;

// The signed frequency of DFT index k of n (the fftshift-ed grid -n/2..n/2-1).
double Freq(int k, int n) { return k < n / 2 ? k : k - n; }

cv::Mat ToComplex(const cv::Mat& real) {
  cv::Mat planes[] = {real, cv::Mat::zeros(real.size(), CV_32F)};
  cv::Mat c;
  cv::merge(planes, 2, c);
  return c;
}

// real(ifft2(fft2(img) .* H)) for a real image and a real transfer function.
cv::Mat FilterReal(const cv::Mat& img, const cv::Mat& H) {
  cv::Mat F, out;
  cv::dft(img, F, cv::DFT_COMPLEX_OUTPUT);
  cv::mulSpectrums(F, H, F, 0);
  cv::idft(F, out, cv::DFT_SCALE | cv::DFT_REAL_OUTPUT);
  return out;
}

}  // namespace

Gist::Gist(const GistOptions& options) : options_(options) {
  LOWVIS_CHECK_ARG(!options.orientations_per_scale.empty(), "orientations_per_scale", "at least one scale",
                   "none");
  for (int o : options.orientations_per_scale) {
    LOWVIS_CHECK_ARG(o >= 1 && o <= 32, "orientations_per_scale", "values in [1, 32]", o);
  }
  LOWVIS_CHECK_ARG(options.grid >= 1 && options.grid <= 16, "grid", "in [1, 16]", options.grid);
  LOWVIS_CHECK_ARG(options.image_size >= 16 && options.image_size <= 1024 && options.image_size % 2 == 0,
                   "image_size", "an even size in [16, 1024]", options.image_size);
  boundary_ = options.image_size / 8;
  const int n = options.image_size + 2 * boundary_;
  const int scales = static_cast<int>(options.orientations_per_scale.size());
  for (int s = 0; s < scales; ++s) {
    const int orientations = options.orientations_per_scale[s];
    const double a = 0.35;
    const double b = 0.3 / std::pow(1.85, s);
    const double c = 16.0 * orientations * orientations / (32.0 * 32.0);
    for (int j = 0; j < orientations; ++j) {
      const double theta = kPi / orientations * j;
      cv::Mat g(n, n, CV_32F);
      for (int y = 0; y < n; ++y) {
        const double fy = Freq(y, n);
        for (int x = 0; x < n; ++x) {
          const double fx = Freq(x, n);
          const double fr = std::sqrt(fx * fx + fy * fy);
          double t = std::atan2(fy, fx) + theta;
          if (t < -kPi) t += 2 * kPi;
          if (t > kPi) t -= 2 * kPi;
          const double e = fr / n / b - 1.0;
          g.at<float>(y, x) = static_cast<float>(std::exp(-10.0 * a * e * e - 2.0 * c * kPi * t * t));
        }
      }
      filters_.push_back(ToComplex(g));
    }
  }
  const int m = options.image_size + 2 * kPrefilterPad;
  const double s1 = kPrefilterFc / std::sqrt(std::log(2.0));
  cv::Mat gf(m, m, CV_32F);
  for (int y = 0; y < m; ++y) {
    for (int x = 0; x < m; ++x) {
      const double fx = Freq(x, m), fy = Freq(y, m);
      gf.at<float>(y, x) = static_cast<float>(std::exp(-(fx * fx + fy * fy) / (s1 * s1)));
    }
  }
  prefilter_ = ToComplex(gf);
}

int Gist::Dimensions() const {
  return options_.grid * options_.grid * static_cast<int>(filters_.size()) * (options_.colour ? 3 : 1);
}

void Gist::Compute(const cv::Mat& image, cv::Mat* descriptor) const {
  const int size = options_.image_size;
  cv::Mat src;
  if (options_.colour) {
    if (image.channels() == 1) {
      cv::cvtColor(image, src, cv::COLOR_GRAY2BGR);
    } else if (image.channels() == 4) {
      cv::cvtColor(image, src, cv::COLOR_BGRA2BGR);
    } else {
      src = image;
    }
  } else {
    src = ToGray8(image, "image");
  }
  // Resize so that the short side is `size`, then crop the centre square (or
  // stretch to the square), and stretch the grey range to [0, 255].
  cv::Mat square;
  if (options_.crop) {
    const double scale = static_cast<double>(size) / std::min(src.cols, src.rows);
    const int rw = std::max(size, static_cast<int>(std::lround(src.cols * scale)));
    const int rh = std::max(size, static_cast<int>(std::lround(src.rows * scale)));
    cv::Mat resized;
    cv::resize(src, resized, cv::Size(rw, rh), 0, 0, cv::INTER_LINEAR);
    resized(cv::Rect((rw - size) / 2, (rh - size) / 2, size, size)).convertTo(square, CV_32F);
  } else {
    cv::Mat resized;
    cv::resize(src, resized, cv::Size(size, size), 0, 0, cv::INTER_LINEAR);
    resized.convertTo(square, CV_32F);
  }
  double lo = 0, hi = 0;
  cv::minMaxLoc(square.reshape(1), &lo, &hi);
  if (hi > lo) square.convertTo(square, CV_32F, 255.0 / (hi - lo), -lo * 255.0 / (hi - lo));
  std::vector<cv::Mat> channels;
  cv::split(square, channels);
  const int nc = static_cast<int>(channels.size());

  // Prefilter: log, high-pass, local contrast normalisation (on the padded image).
  std::vector<cv::Mat> hp(nc);
  cv::Mat energy = cv::Mat::zeros(size + 2 * kPrefilterPad, size + 2 * kPrefilterPad, CV_32F);
  for (int c = 0; c < nc; ++c) {
    cv::Mat l;
    cv::log(channels[c] + 1.0f, l);
    cv::Mat padded;
    cv::copyMakeBorder(l, padded, kPrefilterPad, kPrefilterPad, kPrefilterPad, kPrefilterPad, cv::BORDER_REFLECT);
    hp[c] = padded - FilterReal(padded, prefilter_);
    energy += hp[c] / static_cast<float>(nc);
  }
  cv::Mat mean_sq = energy.mul(energy);
  cv::Mat local = cv::abs(FilterReal(mean_sq, prefilter_));
  cv::sqrt(local, local);
  const cv::Rect inner(kPrefilterPad, kPrefilterPad, size, size);
  const int g = options_.grid;
  std::vector<int> edges(g + 1);
  for (int i = 0; i <= g; ++i) edges[i] = static_cast<int>(std::lround(static_cast<double>(size) * i / g));
  cv::Mat out(1, Dimensions(), CV_32F);
  float* d = out.ptr<float>();
  int k = 0;
  for (int c = 0; c < nc; ++c) {
    cv::Mat normalised = hp[c] / (local + 0.2f);
    cv::Mat padded;
    cv::copyMakeBorder(normalised(inner), padded, boundary_, boundary_, boundary_, boundary_, cv::BORDER_REFLECT);
    cv::Mat F;
    cv::dft(padded, F, cv::DFT_COMPLEX_OUTPUT);
    cv::Mat product, response, planes[2], magnitude;
    for (const cv::Mat& G : filters_) {
      cv::mulSpectrums(F, G, product, 0);
      cv::idft(product, response, cv::DFT_SCALE | cv::DFT_COMPLEX_OUTPUT);
      cv::split(response, planes);
      cv::magnitude(planes[0], planes[1], magnitude);
      const cv::Mat crop = magnitude(cv::Rect(boundary_, boundary_, size, size));
      for (int bx = 0; bx < g; ++bx) {
        for (int by = 0; by < g; ++by) {
          const cv::Rect block(edges[bx], edges[by], edges[bx + 1] - edges[bx], edges[by + 1] - edges[by]);
          d[k++] = static_cast<float>(cv::mean(crop(block))[0]);
        }
      }
    }
  }
  *descriptor = out;
}

}  // namespace lowvis
