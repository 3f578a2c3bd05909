#include "common/base/simd.h"

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <initializer_list>

namespace lodge {
namespace {

SimdLevel DetectSimdLevel() {
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl") &&
      __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512bw")) {
    return __builtin_cpu_supports("avx512bf16") ? SimdLevel::kAvx512Bf16 : SimdLevel::kAvx512;
  }
  if (__builtin_cpu_supports("avx2")) return SimdLevel::kAvx2;
  return SimdLevel::kBaseline;
}

SimdLevel CappedSimdLevel() {
  SimdLevel level = DetectSimdLevel();
  const char* cap = std::getenv("LODGE_MAX_SIMD");
  if (cap == nullptr || *cap == '\0') return level;
  for (SimdLevel l :
       {SimdLevel::kBaseline, SimdLevel::kAvx2, SimdLevel::kAvx512, SimdLevel::kAvx512Bf16}) {
    if (std::strcmp(cap, SimdLevelName(l)) == 0) return l < level ? l : level;
  }
  std::fprintf(
      stderr,
      "lodge: ignoring LODGE_MAX_SIMD=%s (expected baseline, avx2, avx512 or avx512_bf16)\n", cap);
  return level;
}

}  // namespace

SimdLevel ActiveSimdLevel() {
  static const SimdLevel level = CappedSimdLevel();
  return level;
}

const char* SimdLevelName(SimdLevel level) {
  switch (level) {
    case SimdLevel::kBaseline:
      return "baseline";
    case SimdLevel::kAvx2:
      return "avx2";
    case SimdLevel::kAvx512:
      return "avx512";
    case SimdLevel::kAvx512Bf16:
      return "avx512_bf16";
  }
  return "baseline";
}

}  // namespace lodge
