// Run-time CPU feature detection, used to dispatch SIMD kernels. The build
// never enables ISA extensions globally (no -march=native): kernels that need
// them live in their own translation units compiled with the matching flags
// and are only called when the running CPU reports the features.
#pragma once

#include <string>

namespace lowvis {

// Instruction-set features of the running CPU, detected once. On x86 a
// feature is reported only if the OS also saves the register state it needs
// (checked by the compiler runtime via XGETBV).
struct CpuFeatures {
  bool popcnt = false;           // x86 POPCNT
  bool avx2 = false;             // x86 AVX2
  bool avx512f = false;          // x86 AVX-512 Foundation
  bool avx512bw = false;         // x86 AVX-512 Byte/Word
  bool avx512vpopcntdq = false;  // x86 AVX-512 VPOPCNTD/Q
  bool neon = false;             // Arm Advanced SIMD (baseline on AArch64)
};

// The features of the running CPU (detected on the first call, thread-safe).
const CpuFeatures& GetCpuFeatures();

// The detected features as text, e.g. "popcnt avx2 avx512f avx512bw avx512vpopcntdq".
std::string CpuFeaturesString();

}  // namespace lowvis
