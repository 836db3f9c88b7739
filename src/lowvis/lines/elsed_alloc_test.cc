// Checks that ELSED allocates nothing proportional to the image after the
// first call. Global operator new is replaced in this binary only.
#include <atomic>
#include <cstdlib>
#include <new>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

// GCC 12 reports the jump_lengths initializer list of ElsedOptions as
// "maybe uninitialized" once operator new is replaced (a false positive).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include "lowvis/lines/elsed.h"

namespace {
std::atomic<size_t> g_bytes{0};
std::atomic<bool> g_counting{false};
}  // namespace

void* operator new(size_t n) {
  if (g_counting.load(std::memory_order_relaxed)) g_bytes.fetch_add(n, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, size_t) noexcept { std::free(p); }

namespace lowvis {
namespace {

TEST(ElsedAllocation, NoImageSizedAllocationAfterTheFirstCall) {
  cv::Mat image(480, 640, CV_8UC1, cv::Scalar(20));
  cv::RNG rng(5);
  for (int i = 0; i < 80; ++i) {
    cv::rectangle(image, {rng.uniform(0, 600), rng.uniform(0, 440)}, {rng.uniform(20, 640), rng.uniform(20, 480)},
                  cv::Scalar(rng.uniform(40, 255)), cv::FILLED);
  }
  auto detector = CreateElsed();
  Segments segments;
  detector->Detect(image, &segments);
  ASSERT_GT(segments.size(), 50u);
  g_bytes = 0;
  g_counting = true;
  detector->Detect(image, &segments);
  g_counting = false;
  // The image has 307200 pixels. OpenCV's GaussianBlur allocates its row
  // buffers (O(width)) on every call; nothing else may allocate.
  EXPECT_LT(g_bytes.load(), 307200u / 16) << "bytes allocated by the second call";

  ElsedOptions no_blur;
  no_blur.gaussian_ksize = 0;
  auto ours_only = CreateElsed(no_blur);
  ours_only->Detect(image, &segments);
  g_bytes = 0;
  g_counting = true;
  ours_only->Detect(image, &segments);
  g_counting = false;
  EXPECT_EQ(g_bytes.load(), 0u) << "bytes allocated by lowvis code in the second call";
}

}  // namespace
}  // namespace lowvis
