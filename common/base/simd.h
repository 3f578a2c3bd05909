// Run-time SIMD dispatch for the hand-written kernels (audio, chroma, beat, features).
//
// The default build targets x86-64-v2 (SSE4.2; CMake option LODGE_NATIVE=OFF), so one binary
// runs on every node of a cluster. A file with a hot lane kernel compiles the kernel's source
// (a `*_lanes.inc` text) once per level, each copy in its own namespace under a GCC target
// pragma, and calls the copy ActiveSimdLevel() names:
//
//   LODGE_SIMD_BEGIN_AVX512
//   namespace avx512 {
//   #define LODGE_SIMD_AVX512 1
//   #include "common/audio/fft_lanes.inc"
//   #undef LODGE_SIMD_AVX512
//   }  // namespace avx512
//   LODGE_SIMD_END
//
// Everything defined between BEGIN and END (lambdas included) is compiled for that level;
// functions defined elsewhere (std::, Eigen) keep the file's baseline flags, so no
// COMDAT copy compiled for a newer ISA can leak into baseline code (the hazard of per-file
// -m flags). GCC's target pragma does not define __AVX512F__ in C++, so a copy that needs
// intrinsics tests LODGE_SIMD_AVX512 instead.
//
// Bit-identity: the kernels are lane-wise (no operation mixes lanes) and their libraries are
// built with -ffp-contract=off, so every level computes the same IEEE operations in the same
// order and gives the same bits; the golden sha256 tests run at every level (ctest labels
// golden with LODGE_MAX_SIMD=baseline|avx2).
//
// LODGE_MAX_SIMD (environment: baseline | avx2 | avx512 | avx512_bf16) caps the level, like
// oneDNN's ONEDNN_MAX_CPU_ISA: for tests and for reproducing a slower node. Read once per process.
#ifndef LODGE_COMMON_BASE_SIMD_H_
#define LODGE_COMMON_BASE_SIMD_H_

namespace lodge {

enum class SimdLevel : int {
  kBaseline = 0,    // x86-64-v2: SSE4.2 (GCC vector extensions lowered to 128-bit ops)
  kAvx2 = 1,        // AVX2 (x86-64-v3 without FMA use: the kernels never contract)
  kAvx512 = 2,      // AVX-512 F/VL/DQ/BW, 512-bit vectors preferred
  kAvx512Bf16 = 3,  // kAvx512 and AVX512-BF16 (vcvtneps2bf16: the bf16 roundings, softmax.h)
};

// The highest level the CPU and OS support (GCC's __builtin_cpu_supports, which checks XCR0),
// capped by LODGE_MAX_SIMD. An unknown LODGE_MAX_SIMD value is ignored with a warning on stderr.
SimdLevel ActiveSimdLevel();
// "baseline", "avx2", "avx512", "avx512_bf16".
const char* SimdLevelName(SimdLevel level);

// Of a kernel (or a table of kernels) compiled once per level, the copy for `level`:
// PickForLevel(level, avx512::F, avx2::F, baseline::F). A kernel without a copy of its own for
// kAvx512Bf16 runs its AVX-512 copy there.
template <typename T>
T PickForLevel(SimdLevel level, T avx512, T avx2, T baseline) {
  switch (level) {
    case SimdLevel::kAvx512Bf16:
    case SimdLevel::kAvx512:
      return avx512;
    case SimdLevel::kAvx2:
      return avx2;
    case SimdLevel::kBaseline:
      break;
  }
  return baseline;
}

}  // namespace lodge

#define LODGE_SIMD_BEGIN_AVX2 _Pragma("GCC push_options") _Pragma("GCC target(\"avx2\")")
#define LODGE_SIMD_BEGIN_AVX512 \
  _Pragma("GCC push_options")   \
      _Pragma("GCC target(\"avx2,avx512f,avx512vl,avx512dq,avx512bw,prefer-vector-width=512\")")
// clang-format off
#define LODGE_SIMD_BEGIN_AVX512_BF16 \
  _Pragma("GCC push_options") \
  _Pragma("GCC target(\"avx2,avx512f,avx512vl,avx512dq,avx512bw,avx512bf16,prefer-vector-width=512\")")
// clang-format on
#define LODGE_SIMD_END _Pragma("GCC pop_options")

#endif  // LODGE_COMMON_BASE_SIMD_H_
