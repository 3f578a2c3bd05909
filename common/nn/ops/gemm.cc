#include "common/nn/ops/gemm.h"

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <new>
#include <utility>

#include <Eigen/Core>

#include "common/base/check.h"

namespace lodge::nn::ops {
namespace {

using Eigen::Index;
constexpr size_t kAlignFloats = 16;  // 64 bytes

// Eigen's blocking sizes for a col-major product (rows, cols, depth) and the packed panel sizes
// general_matrix_matrix_product::run uses: kc * min(rows, mc) and kc * min(cols, nc).
struct BlockSizes {
  Index mc, nc, kc;
  size_t padded_a, size_b;
};
BlockSizes ComputeBlockSizes(Index rows, Index cols, Index depth) {
  BlockSizes s{rows, cols, depth, 0, 0};
  Eigen::internal::computeProductBlockingSizes<float, float, 1, Index>(s.kc, s.mc, s.nc, 1);
  const size_t size_a = static_cast<size_t>(s.kc) * std::min(rows, s.mc);
  s.size_b = static_cast<size_t>(s.kc) * std::min(cols, s.nc);
  s.padded_a = (size_a + kAlignFloats - 1) / kAlignFloats * kAlignFloats;
  return s;
}

// Eigen's level-3 blocking with buffers supplied by the workspace.
class WorkspaceBlocking : public Eigen::internal::level3_blocking<float, float> {
 public:
  WorkspaceBlocking(Index rows, Index cols, Index depth, GemmWorkspace& ws) {
    const BlockSizes s = ComputeBlockSizes(rows, cols, depth);
    this->m_mc = s.mc;
    this->m_nc = s.nc;
    this->m_kc = s.kc;
    float* base = ws.Get(s.padded_a + s.size_b);
    this->m_blockA = base;
    this->m_blockB = base + s.padded_a;
  }
};

// Col-major view: C^T (n, m) = Lhs (n, k) * Rhs (k, m).
template <int LhsOrder, int RhsOrder>
void Run(const float* lhs, Index lhs_stride, const float* rhs, Index rhs_stride, float* c,
         Index ldc, Index n, Index m, Index k, GemmWorkspace& ws) {
  WorkspaceBlocking blocking(n, m, k, ws);
  Eigen::internal::general_matrix_matrix_product<Index, float, LhsOrder, false, float, RhsOrder,
                                                 false, Eigen::ColMajor, 1>::run(
      n, m, k, lhs, lhs_stride, rhs, rhs_stride, c, 1, ldc, 1.0f, blocking, nullptr);
}

void ZeroRows(float* c, int64_t ldc, int64_t m, int64_t n) {
  for (int64_t r = 0; r < m; ++r) std::memset(c + r * ldc, 0, sizeof(float) * n);
}

}  // namespace

size_t GemmWorkspaceFloats(int64_t m, int64_t n, int64_t k) {
  if (m <= 0 || n <= 0 || k <= 0) return 0;
  const BlockSizes s = ComputeBlockSizes(n, m, k);  // both products run as C^T (n, m)
  return s.padded_a + s.size_b;
}

GemmWorkspace::GemmWorkspace(GemmWorkspace&& other) noexcept
    : data_(std::exchange(other.data_, nullptr)), capacity_(std::exchange(other.capacity_, 0)) {}

GemmWorkspace& GemmWorkspace::operator=(GemmWorkspace&& other) noexcept {
  if (this != &other) {
    std::free(data_);
    data_ = std::exchange(other.data_, nullptr);
    capacity_ = std::exchange(other.capacity_, 0);
  }
  return *this;
}

GemmWorkspace::~GemmWorkspace() { std::free(data_); }

float* GemmWorkspace::Get(size_t floats) {
  if (floats > capacity_) {
    const size_t bytes = (floats * sizeof(float) + 63) / 64 * 64;
    void* p = std::aligned_alloc(64, bytes);
    if (p == nullptr) throw std::bad_alloc();
    std::free(data_);
    data_ = static_cast<float*>(p);
    capacity_ = bytes / sizeof(float);
  }
  return data_;
}

void GemmABt(const float* a, int64_t lda, const float* b, int64_t ldb, float* c, int64_t ldc,
             int64_t m, int64_t n, int64_t k, bool accumulate, GemmWorkspace& ws) {
  LODGE_CHECK(m >= 0 && n >= 0 && k >= 0 && lda >= k && ldb >= k && ldc >= n, "GemmABt dims");
  if (!accumulate) ZeroRows(c, ldc, m, n);
  if (m == 0 || n == 0 || k == 0) return;
  // C^T = B * A^T: B row-major (n, k); A^T is col-major (k, m) with stride lda.
  Run<Eigen::RowMajor, Eigen::ColMajor>(b, ldb, a, lda, c, ldc, n, m, k, ws);
}

void GemmAB(const float* a, int64_t lda, const float* b, int64_t ldb, float* c, int64_t ldc,
            int64_t m, int64_t n, int64_t k, bool accumulate, GemmWorkspace& ws) {
  LODGE_CHECK(m >= 0 && n >= 0 && k >= 0 && lda >= k && ldb >= n && ldc >= n, "GemmAB dims");
  if (!accumulate) ZeroRows(c, ldc, m, n);
  if (m == 0 || n == 0 || k == 0) return;
  // C^T = B^T * A^T: B^T is col-major (n, k) with stride ldb; A^T col-major (k, m), stride lda.
  Run<Eigen::ColMajor, Eigen::ColMajor>(b, ldb, a, lda, c, ldc, n, m, k, ws);
}

}  // namespace lodge::nn::ops
