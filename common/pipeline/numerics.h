// Numerics fingerprint: what decides the last bits of this process's network outputs.
//
// LODGE's outputs are byte-identical for any worker count and any failure because every window
// is a pure function of its task, but only between processes whose arithmetic is the same:
// another kernel ISA (Eigen compiled for SSE4.2 vs AVX-512 sums a GEMM in another order), another
// precision, or another library version (glibc libm, SLEEF) can change the last bits. So every
// worker reports its Numerics in READY, and the coordinator keeps a job's windows on one
// fingerprint (proto/README.md, "Numerics"). The music features are not part of it: their
// kernels are bit-identical at every SIMD level (common/base/simd.h).
//
//   isa        the instruction set the numerical kernels were compiled for: lodge's own code
//              (Eigen's packet kernels) is fixed at compile time ("sse4.2" for the default
//              x86-64-v2 build, "avx512f+avx2+fma" for a -DLODGE_NATIVE=ON build on an AVX-512
//              machine). A GEMM library that picks kernels at run time appends its own ISA here.
//   precision  "fp32" | "bf16" (nn::ops::Precision of the networks' GEMMs).
//   libraries  "name version[:variant]" of everything else in the arithmetic: the compiler,
//              Eigen, glibc's libm (":fma" where the CPU makes glibc pick its FMA variants),
//              SLEEF with the timestep-embedding variant this CPU uses (nn/ops/sinusoidal.h).
//
// ToString() is the canonical form sent on the wire and compared for equality:
//   "isa=<isa>;precision=<p>;libs=<lib1>,<lib2>,..." (libraries sorted; ';' and ',' in a value
//   become '_'). Fingerprint() is "n" + the first 12 hex digits of its SHA-256, for display.
//
// Thread safety: LocalNumerics() may be called from any thread.
#ifndef LODGE_COMMON_PIPELINE_NUMERICS_H_
#define LODGE_COMMON_PIPELINE_NUMERICS_H_

#include <string>
#include <string_view>
#include <vector>

#include "common/nn/ops/gemm.h"

namespace lodge::pipeline {

struct Numerics {
  std::string isa;
  std::string precision = "fp32";
  std::vector<std::string> libraries;

  std::string ToString() const;
  std::string Fingerprint() const;
};

// The fingerprint of this process's numerics at a GEMM precision (a pure function of the build,
// the CPU and the precision). The GEMM library's dispatched ISA (nn::ops::DescribeGemm) is
// appended to `isa`, its name and version to `libraries`.
Numerics LocalNumerics(nn::ops::Precision precision = nn::ops::Precision::kFp32);

// Fingerprint() of a canonical string; "unknown" for an empty one (a peer that sent none).
std::string NumericsFingerprint(std::string_view canonical);

}  // namespace lodge::pipeline

#endif  // LODGE_COMMON_PIPELINE_NUMERICS_H_
