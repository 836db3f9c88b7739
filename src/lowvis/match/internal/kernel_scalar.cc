// Portable scalar Hamming kernels (no ISA flags; __builtin_popcountll).
#define LOWVIS_KERNEL_SUFFIX Scalar
#include "lowvis/match/internal/kernel_scalar_impl.inc"
