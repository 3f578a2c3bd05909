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

// Eigen's level-3 blocking with buffers supplied by the workspace.
class WorkspaceBlocking : public Eigen::internal::level3_blocking<float, float> {
 public:
  WorkspaceBlocking(Index rows, Index cols, Index depth, GemmWorkspace& ws) {
    this->m_mc = rows;
    this->m_nc = cols;
    this->m_kc = depth;
    Eigen::internal::computeProductBlockingSizes<float, float, 1, Index>(this->m_kc, this->m_mc,
                                                                  this->m_nc, 1);
    // general_matrix_matrix_product::run uses kc * min(rows, mc) and kc * min(cols, nc).
    const size_t size_a = static_cast<size_t>(this->m_kc) * std::min(rows, this->m_mc);
    const size_t size_b = static_cast<size_t>(this->m_kc) * std::min(cols, this->m_nc);
    const size_t padded_a = (size_a + kAlignFloats - 1) / kAlignFloats * kAlignFloats;
    float* base = ws.Get(padded_a + size_b);
    this->m_blockA = base;
    this->m_blockB = base + padded_a;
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
