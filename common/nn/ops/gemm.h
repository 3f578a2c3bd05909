// Single-precision GEMM on row-major operands with a caller-owned packing workspace.
//
//   GemmABt: C (m, n) (+)= A (m, k) * B^T, B stored (n, k)   (x W^T of a Linear, Q K^T)
//   GemmAB:  C (m, n) (+)= A (m, k) * B,   B stored (k, n)   (P V of attention)
// All row-major with leading dimensions lda/ldb/ldc (>= row length). With accumulate == false C
// is overwritten, otherwise the product is added to it (so C = bias rows, then accumulate, is
// torch's addmm order).
//
// Why not a plain Eigen product expression: Eigen's GEMM packs operand panels into a blocking
// workspace it allocates on every call when the panels exceed EIGEN_STACK_ALLOCATION_LIMIT
// (128 KiB) - for this model's FF and projection products that is a heap allocation (and fresh
// pages) per GEMM per layer. This calls the very same Eigen kernel
// (internal::general_matrix_matrix_product, Eigen 3.4) with blocking buffers taken from a
// GemmWorkspace (reserved once per request with GemmWorkspaceFloats, grown if ever too small),
// so the numbers are Eigen's and Forward calls allocate nothing.
//
// GemmWorkspace is per request (one per DecoderScratch); not thread-safe.
#ifndef LODGE_COMMON_NN_OPS_GEMM_H_
#define LODGE_COMMON_NN_OPS_GEMM_H_

#include <cstddef>
#include <cstdint>

namespace lodge::nn::ops {

class GemmWorkspace {
 public:
  GemmWorkspace() = default;
  GemmWorkspace(const GemmWorkspace&) = delete;
  GemmWorkspace& operator=(const GemmWorkspace&) = delete;
  GemmWorkspace(GemmWorkspace&& other) noexcept;
  GemmWorkspace& operator=(GemmWorkspace&& other) noexcept;
  ~GemmWorkspace();

  // 64-byte aligned buffer of at least `floats` floats (grows, never shrinks).
  float* Get(size_t floats);
  size_t capacity() const { return capacity_; }

 private:
  float* data_ = nullptr;
  size_t capacity_ = 0;
};

// Workspace floats a GemmABt / GemmAB call of this (m, n, k) needs (Eigen's blocking sizes);
// reserving the maximum over a pass's products up front makes even the first pass allocation-free.
size_t GemmWorkspaceFloats(int64_t m, int64_t n, int64_t k);

void GemmABt(const float* a, int64_t lda, const float* b, int64_t ldb, float* c, int64_t ldc,
             int64_t m, int64_t n, int64_t k, bool accumulate, GemmWorkspace& ws);
void GemmAB(const float* a, int64_t lda, const float* b, int64_t ldb, float* c, int64_t ldc,
            int64_t m, int64_t n, int64_t k, bool accumulate, GemmWorkspace& ws);

}  // namespace lodge::nn::ops

#endif  // LODGE_COMMON_NN_OPS_GEMM_H_
