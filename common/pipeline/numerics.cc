#include "common/pipeline/numerics.h"

#include <gnu/libc-version.h>
#include <sleef.h>

#include <Eigen/Core>
#include <algorithm>

#include "common/base/sha256.h"
#include "common/nn/ops/sinusoidal.h"

namespace lodge::pipeline {
namespace {

// The ISA extensions this translation unit (like every lodge target: lodge_options) was
// compiled for, from the compiler's predefined macros.
std::string CompiledIsa() {
  std::vector<std::string> parts;
#if defined(__AVX512F__)
  parts.push_back("avx512f");
#endif
#if defined(__AVX512BF16__)
  parts.push_back("avx512bf16");
#endif
#if defined(__AVX2__)
  parts.push_back("avx2");
#elif defined(__AVX__)
  parts.push_back("avx");
#endif
#if defined(__FMA__)
  parts.push_back("fma");
#endif
#if defined(__SSE4_2__)
  if (parts.empty()) parts.push_back("sse4.2");
#endif
  if (parts.empty()) parts.push_back("sse2");
  std::string out;
  for (const std::string& p : parts) out += (out.empty() ? "" : "+") + p;
  return out;
}

std::string Clean(std::string s) {
  std::replace(s.begin(), s.end(), ';', '_');
  std::replace(s.begin(), s.end(), ',', '_');
  return s;
}

}  // namespace

std::string Numerics::ToString() const {
  std::vector<std::string> libs;
  for (const std::string& l : libraries) libs.push_back(Clean(l));
  std::sort(libs.begin(), libs.end());
  std::string out = "isa=" + Clean(isa) + ";precision=" + Clean(precision) + ";libs=";
  for (size_t i = 0; i < libs.size(); ++i) out += (i ? "," : "") + libs[i];
  return out;
}

std::string Numerics::Fingerprint() const { return NumericsFingerprint(ToString()); }

std::string NumericsFingerprint(std::string_view canonical) {
  if (canonical.empty()) return "unknown";
  // Appended rather than "n" + temporary, which GCC 12 flags with a false -Wrestrict (GCC bug
  // 105329).
  std::string id = "n";
  id += Sha256Hex(canonical.data(), canonical.size()).substr(0, 12);
  return id;
}

Numerics LocalNumerics(nn::ops::Precision precision) {
  Numerics n;
  const nn::ops::GemmInfo gemm = nn::ops::DescribeGemm(precision);
  n.isa = CompiledIsa() + "+" + gemm.backend + ":" + gemm.isa;
  n.precision = gemm.precision;
  n.libraries.push_back(gemm.backend + " " + gemm.version);
#if defined(__clang__)
  n.libraries.push_back("clang " __clang_version__);
#elif defined(__GNUC__)
  n.libraries.push_back("gcc " __VERSION__);
#endif
  n.libraries.push_back("eigen " + std::to_string(EIGEN_WORLD_VERSION) + "." +
                        std::to_string(EIGEN_MAJOR_VERSION) + "." +
                        std::to_string(EIGEN_MINOR_VERSION));
  // glibc selects FMA variants of exp/log/pow/sin/cos (ifunc) on CPUs with FMA and AVX2.
  const bool fma = __builtin_cpu_supports("fma") && __builtin_cpu_supports("avx2");
  n.libraries.push_back(std::string("glibc-libm ") + gnu_get_libc_version() + (fma ? ":fma" : ""));
  const bool sleef_fma = nn::ops::DetectTimestepMath() == nn::ops::TimestepMath::kSleefFma;
  n.libraries.push_back(
      "sleef " + std::to_string(SLEEF_VERSION_MAJOR) + "." + std::to_string(SLEEF_VERSION_MINOR) +
      "." + std::to_string(SLEEF_VERSION_PATCHLEVEL) + (sleef_fma ? ":purecfma" : ":unused-libm"));
  return n;
}

}  // namespace lodge::pipeline
