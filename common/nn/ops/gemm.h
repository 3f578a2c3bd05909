// The GEMMs of the two LODGE networks, on row-major operands, through a GEMM library chosen at
// run time (GemmBackend; default oneDNN, which picks its kernels for the running CPU itself, so
// speed does not depend on -march):
//
//   GemmABt: C (m, n) (+)= A (m, k) * B^T, B stored (n, k)   (Q K^T)
//   GemmAB:  C (m, n) (+)= A (m, k) * B,   B stored (k, n)   (P V of attention)
//   Dense:   Y (m, n)  = X (m, k) * W^T + bias [then GELU(erf)], W (n, k) fp32 or bf16
//            (a Linear layer; bias and GELU are fused into the library call, oneDNN post-ops)
// All row-major with leading dimensions lda/ldb/ldc (>= row length). With accumulate == false C
// is overwritten, otherwise the product is added to it.
//
// Threads and determinism: every product is cut into column tiles of kTileCols (the last one
// narrower) whose boundaries depend only on n; each tile is one single-threaded library call, so
// every output element is summed over k by one kernel in one order whatever the thread count.
// The tiles of one product are spread over the workspace's IntraOpPool (GemmABt/GemmAB/Dense);
// the *InSlot variants run the whole product as one library call on the calling pool slot (for
// callers that already split work over the pool, e.g. attention heads: their tiling is one
// call at any thread count, and a 259-column score block is not cut into 128 + 128 + 3). A bf16
// Dense on packed weights whose y is dense and whole tiles wide is cut into blocks of 64 rows
// instead, each one whole-width call (no tile buffer to copy out; the blocks depend only on m).
// No library call splits k (oneDNN gets one thread per call: PinLibraryThreadsToOne), so results
// are bit-identical for 1..N threads (tests/nn/nn_ops_test.cc: ThreadCountInvariance).
//
// Precision: kBf16 multiplies bf16 inputs (X rounded to bf16 per call, W converted once at load)
// with fp32 accumulation and fp32 output; oneDNN uses AVX512-BF16 / AMX where the CPU has them
// and a portable path elsewhere. Only the oneDNN backend has bf16.
//
// GemmWorkspace: per request (one per DecoderScratch). It owns the pool and the library's
// primitives, created once per (shape, strides, epilogue) on first use and reused for every later
// step, and their scratch buffers (oneDNN's user scratchpad). A later call with a cached shape
// allocates nothing of ours, but oneDNN 2.6.3's matmul runs its gemm:jit driver for every shape
// here (f32 and bf16; its brgemm matmul is not built for them), and that driver allocates its A/B
// packing buffers with posix_memalign inside every call (about 74 KB; outside the scratchpad, not
// reachable through the API); execute also makes a few < 1 KiB argument maps. The tests bound
// the large ones by library_calls(). bf16 Dense with packed weights (PackedBf16Weight) runs the
// brgemm inner product instead, which keeps to the scratchpad and is 7-13 % faster; in fp32 that
// primitive was 15-25 % slower than matmul (1 thread, 256x512x512), so fp32 stays on matmul.
// Not thread-safe; one per window.
//
// The numerics fingerprint (GemmFingerprint) names what decides the last bits: library, version,
// kernel ISA actually dispatched on this CPU, precision.
#ifndef LODGE_COMMON_NN_OPS_GEMM_H_
#define LODGE_COMMON_NN_OPS_GEMM_H_

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "common/base/status.h"

namespace lodge::nn::ops {

class IntraOpPool;

enum class Precision { kFp32, kBf16 };
// OpenBLAS was measured too but is not linked: its pthread build starts threads from a library
// constructor, before a process can block SIGTERM for its signal thread.
enum class GemmBackend { kOneDnn, kEigen };

const char* PrecisionName(Precision p);                       // "fp32" | "bf16"
StatusOr<Precision> ParsePrecision(const std::string& name);  // error names the value
const char* GemmBackendName(GemmBackend b);                   // "onednn" | "eigen"
StatusOr<GemmBackend> ParseGemmBackend(const std::string& name);

// What the fingerprint records. isa: the kernel ISA the library dispatches to on this CPU
// (oneDNN: dnnl_get_effective_cpu_isa, e.g. "avx512_core_bf16"; Eigen: the compile-time SIMD
// of this binary).
struct GemmInfo {
  std::string backend;    // "onednn"
  std::string version;    // "2.6.3"
  std::string isa;        // "avx512_core_bf16"
  std::string precision;  // "fp32" | "bf16"
};
GemmInfo DescribeGemm(Precision precision, GemmBackend backend = GemmBackend::kOneDnn);
// One line for READY / `lodge workers` / job JSON: "onednn-2.6.3/avx512_core_bf16/fp32".
std::string GemmFingerprint(Precision precision, GemmBackend backend = GemmBackend::kOneDnn);

// OkStatus when `precision` runs on this CPU with `backend`; else an error naming the precision,
// the library and the dispatched ISA (oneDNN 2.6.3 has no bf16 matmul below AVX-512; the
// Eigen backend has no bf16). Checked by the networks' Load before any GEMM runs.
Status CheckPrecisionSupported(Precision precision, GemmBackend backend = GemmBackend::kOneDnn);

// The GEMM library runs single-threaded on the calling thread (oneDNN's OpenMP team of 1).
// Called by every IntraOpPool thread and by GemmWorkspace for its creating thread.
void PinLibraryThreadsToOne();

// Output columns per library call (see "Threads and determinism").
inline constexpr int64_t kTileCols = 128;

// bf16 storage: the upper 16 bits of an IEEE float, rounded to nearest even (NaN kept quiet).
// ConvertToBf16 is compiled once per SIMD level and picked at run time (softmax.cc: the same
// bits at every level).
using Bf16 = uint16_t;
void ConvertToBf16(const float* x, int64_t n, Bf16* out);

// A bf16 dense weight packed once, at load, for the library's inner-product kernel: oneDNN's
// brgemm inner product on AVX512-BF16 reads weights blocked for it and packs nothing per call
// (measured 7-13 % faster than its matmul at the model's shapes, 1 thread, 9 layers' weights).
// One block per kTileCols-row tile of the output (the tiles of "Threads and determinism"), in
// the layout the primitive asks for, which does not depend on the row count m. Empty where that
// kernel is not dispatched (no AVX512-BF16): Dense then multiplies the plain bf16 copy through
// matmul. Immutable after Pack; shared by every request.
class PackedBf16Weight {
 public:
  PackedBf16Weight() = default;
  // w: (out, in) row-major bf16. Empty if the CPU's inner product for it is not brgemm.
  static PackedBf16Weight Pack(const Bf16* w, int64_t out, int64_t in);
  bool empty() const { return data_ == nullptr; }
  int64_t out() const { return out_; }
  int64_t in() const { return in_; }
  size_t bytes() const { return bytes_; }
  // The packed block of output tile t (rows t * kTileCols ..).
  const void* tile(int64_t t) const { return data_.get() + offsets_[static_cast<size_t>(t)]; }

 private:
  struct Free {
    void operator()(void* p) const;
  };
  std::unique_ptr<uint8_t[], Free> data_;
  std::vector<size_t> offsets_;
  size_t bytes_ = 0;
  int64_t out_ = 0, in_ = 0;
};

// A dense layer's weight: (out, in) row-major, fp32 (bundle view) and, for kBf16, a bf16 copy
// and optionally its packed blocks (packed_tile0: the packed tile of this weight's output row
// 0, for a view of rows of a larger packed weight; ops/gemm.h PackedBf16Weight).
struct DenseWeight {
  const float* f32 = nullptr;
  const Bf16* bf16 = nullptr;
  int64_t out = 0, in = 0;
  const PackedBf16Weight* packed = nullptr;
  int64_t packed_tile0 = 0;
};

class GemmWorkspace {
 public:
  explicit GemmWorkspace(int threads = 1, GemmBackend backend = GemmBackend::kOneDnn);
  GemmWorkspace(GemmWorkspace&& other) noexcept;
  GemmWorkspace& operator=(GemmWorkspace&& other) noexcept;
  ~GemmWorkspace();

  int threads() const;
  GemmBackend backend() const;
  // GEMM library calls made so far (every column tile of every product counts one).
  int64_t library_calls() const;
  IntraOpPool& pool();
  struct Impl;
  Impl& impl() { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

void GemmABt(const float* a, int64_t lda, const float* b, int64_t ldb, float* c, int64_t ldc,
             int64_t m, int64_t n, int64_t k, bool accumulate, GemmWorkspace& ws);
void GemmAB(const float* a, int64_t lda, const float* b, int64_t ldb, float* c, int64_t ldc,
            int64_t m, int64_t n, int64_t k, bool accumulate, GemmWorkspace& ws);
void GemmABtInSlot(const float* a, int64_t lda, const float* b, int64_t ldb, float* c, int64_t ldc,
                   int64_t m, int64_t n, int64_t k, bool accumulate, GemmWorkspace& ws, int slot);
void GemmABInSlot(const float* a, int64_t lda, const float* b, int64_t ldb, float* c, int64_t ldc,
                  int64_t m, int64_t n, int64_t k, bool accumulate, GemmWorkspace& ws, int slot);

// The same on bf16 operands (fp32 accumulation and output; oneDNN only): attention's products
// in bf16 precision (ops/attention.h).
void GemmABtInSlot(const Bf16* a, int64_t lda, const Bf16* b, int64_t ldb, float* c, int64_t ldc,
                   int64_t m, int64_t n, int64_t k, GemmWorkspace& ws, int slot);
void GemmABInSlot(const Bf16* a, int64_t lda, const Bf16* b, int64_t ldb, float* c, int64_t ldc,
                  int64_t m, int64_t n, int64_t k, GemmWorkspace& ws, int slot);

// y (m, w.out) = x (m, w.in) W^T + bias (w.out) [GELU]; bf16 when `precision` is kBf16 (then
// w.bf16 must be set). With w.packed the inner-product kernel runs on the packed blocks: where
// y is dense (ldy == w.out), w.out is whole tiles and the library's layout of the whole weight
// is the packed tiles end to end, in 64-row blocks straight into y, each block's rows of x
// rounded to bf16 by its own task; else per column tile, into a per-slot tile buffer copied
// into y. y must not alias x.
void Dense(const float* x, int64_t ldx, const DenseWeight& w, const float* bias, bool gelu,
           Precision precision, float* y, int64_t ldy, int64_t m, GemmWorkspace& ws);

// Dense in bf16 precision with bf16 activations on either side: the input is x (fp32, rounded
// here) or xb (already bf16, (m, w.in) dense), the output y (fp32, ldy) or yb (bf16, (m, w.out)
// dense), exactly one of each. yb holds the fp32 results rounded to nearest even as
// ConvertToBf16 does, except that a result below 2^-126 in magnitude may become zero (the
// library's rounding on the packed path). Dense(kBf16) is DenseBf16(x, .., y, ..).
void DenseBf16(const float* x, int64_t ldx, const Bf16* xb, const DenseWeight& w, const float* bias,
               bool gelu, float* y, int64_t ldy, Bf16* yb, int64_t m, GemmWorkspace& ws);

// One product of DenseBf16Rows: DenseBf16's operands.
struct DenseJob {
  const float* x = nullptr;
  int64_t ldx = 0;
  const Bf16* xb = nullptr;
  DenseWeight w;
  const float* bias = nullptr;
  bool gelu = false;
  float* y = nullptr;
  int64_t ldy = 0;
  Bf16* yb = nullptr;
};
// Row-wise work that makes the products' inputs: fn(ctx, r0, r1) computes rows [r0, r1) and
// touches no other row (the caller's FiLM residual / LayerNorm / rotary of a layer).
struct RowPrologue {
  void (*fn)(const void* ctx, int64_t r0, int64_t r1) = nullptr;
  const void* ctx = nullptr;
};
template <typename Fn>
RowPrologue MakeRowPrologue(const Fn& fn) {
  return RowPrologue{
      [](const void* ctx, int64_t r0, int64_t r1) { (*static_cast<const Fn*>(ctx))(r0, r1); }, &fn};
}
// 1..4 DenseBf16 products over the same m rows, after `prologue` (may be empty). Where every
// product takes the packed whole-width path they run as one pass over the pool: each 64-row
// block's task runs the prologue on its rows, then those rows of every product (one barrier
// instead of one per op, and a block's rows stay in its core's cache); else the prologue runs
// over the pool first and the products one after the other. The same bits either way.
void DenseBf16Rows(const DenseJob* jobs, int num_jobs, int64_t m, const RowPrologue& prologue,
                   GemmWorkspace& ws);

}  // namespace lodge::nn::ops

#endif  // LODGE_COMMON_NN_OPS_GEMM_H_
