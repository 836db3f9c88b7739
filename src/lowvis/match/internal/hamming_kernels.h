// Plain interface between the Hamming dispatcher (hamming_dispatch.cc) and the
// ISA-specific kernel translation units. Each kernel_*.cc file is compiled
// with its own ISA flags (see CMakeLists.txt) and includes only this header
// and <cstdint>/<cstring>/<immintrin.h>: no inline function or template that
// could also be instantiated in a generic translation unit, so the linker can
// never pick an AVX-512 copy of shared code for a CPU without AVX-512.
//
// Adding a kernel (e.g. NEON): write kernel_neon.cc with the two functions
// below, add it to CMakeLists.txt with its flags, and add a row to the kernel
// table in hamming_dispatch.cc with its lane count and CPU feature test.
#pragma once

#include <cstdint>

namespace lowvis::match_internal {

// A train set packed for a kernel: rows are grouped in blocks of `lanes`
// rows; word w (8 descriptor bytes, little-endian, zero-padded at the end of
// the descriptor) of row r is at
//   data[((r / lanes) * words + w) * lanes + r % lanes].
// Rows past `rows` in the last block are zero. lanes == 1 is plain row-major.
// `data` is 64-byte aligned.
struct PackedTrain {
  const uint64_t* data = nullptr;
  int rows = 0;   // real rows
  int words = 0;  // 64-bit words per row (>= 1)
  int lanes = 1;  // rows per block
};

// A candidate as one integer: (distance << 32) | train index, so that
// unsigned comparison orders by (distance, index). kNoKey = no candidate.
constexpr uint64_t kNoKey = ~uint64_t{0};

// For each query i < nq (row-major, train.words words each, zero-padded like
// the train rows), writes the two smallest keys over all train rows to
// out[2 * i] <= out[2 * i + 1]; kNoKey where train has fewer rows.
// nq must be a multiple of 8 (the caller pads with zero rows).
using Top2Fn = void (*)(const PackedTrain& train, const uint64_t* queries, int nq, uint64_t* out);

// Hamming distance of one query (train.words words) to every train row:
// dist[r] for r < train.rows. `dist` has room for a whole number of blocks
// (round_up(rows, lanes) entries); entries past rows are unspecified.
using DistancesFn = void (*)(const PackedTrain& train, const uint64_t* query, uint32_t* dist);

// Distances of one query to the row-major rows[ids[i]] (words words each).
using GatherFn = void (*)(const uint64_t* rows, int words, const uint32_t* ids, int n,
                          const uint64_t* query, uint32_t* dist);

// Portable C++ (no ISA flags): lanes = 1.
void Top2Scalar(const PackedTrain& train, const uint64_t* queries, int nq, uint64_t* out);
void DistancesScalar(const PackedTrain& train, const uint64_t* query, uint32_t* dist);
void GatherScalar(const uint64_t* rows, int words, const uint32_t* ids, int n,
                  const uint64_t* query, uint32_t* dist);

#if defined(__x86_64__) || defined(__i386__)
#define LOWVIS_MATCH_X86_KERNELS 1
// The scalar code compiled with -mpopcnt: lanes = 1.
void Top2Popcnt(const PackedTrain& train, const uint64_t* queries, int nq, uint64_t* out);
void DistancesPopcnt(const PackedTrain& train, const uint64_t* query, uint32_t* dist);
void GatherPopcnt(const uint64_t* rows, int words, const uint32_t* ids, int n,
                  const uint64_t* query, uint32_t* dist);
// AVX2, nibble-LUT popcount (Mula) with vpshufb + vpsadbw: lanes = 4.
void Top2Avx2(const PackedTrain& train, const uint64_t* queries, int nq, uint64_t* out);
void DistancesAvx2(const PackedTrain& train, const uint64_t* query, uint32_t* dist);
// AVX-512F + VPOPCNTDQ: lanes = 8.
void Top2Avx512(const PackedTrain& train, const uint64_t* queries, int nq, uint64_t* out);
void DistancesAvx512(const PackedTrain& train, const uint64_t* query, uint32_t* dist);
#endif

}  // namespace lowvis::match_internal
