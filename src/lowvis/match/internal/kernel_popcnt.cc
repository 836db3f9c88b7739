// The scalar Hamming kernels compiled with -mpopcnt (x86 only; see CMakeLists.txt).
#if defined(__x86_64__) || defined(__i386__)
#define LOWVIS_KERNEL_SUFFIX Popcnt
#include "lowvis/match/internal/kernel_scalar_impl.inc"
#endif
