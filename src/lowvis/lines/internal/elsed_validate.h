// ELSED's validation kernel types, and its SIMD paths. Kept free of heavy
// includes: the AVX2 translation unit that includes it is compiled with
// -mavx2, and no inline function it instantiates may be shared with baseline
// code.
#pragma once

#include <cstdint>

namespace lowvis::internal {

// The line a segment's pixels are validated against (ELSED's final
// validation on gradient orientation).
struct ValidationLine {
  double cx = 0, cy = 0;     // a point of the line
  double nx = 0, ny = 1;     // its unit normal
  double tan_tolerance = 0;  // tan of the orientation tolerance
};

#if defined(__x86_64__) || defined(__i386__)
#define LOWVIS_ELSED_X86_KERNELS 1
// ValidateOrientation over the first n pixels, n a multiple of 4, on planes
// (dx, dy) of w x h >= 2x2; AVX2 (call only when the CPU has it).
int ValidateOrientationAvx2(const int16_t* dx,
                            const int16_t* dy,
                            int w,
                            int h,
                            const int32_t* x,
                            const int32_t* y,
                            int n,
                            const ValidationLine& line,
                            double* abs_dot);
#endif

}  // namespace lowvis::internal
