#include "common/nn/ops/gemm.h"

#include <omp.h>

#include <Eigen/Core>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <new>
#include <oneapi/dnnl/dnnl.hpp>
#include <utility>
#include <vector>

#include "common/base/check.h"
#include "common/nn/ops/activations.h"
#include "common/nn/ops/intra_op_pool.h"

namespace lodge::nn::ops {
namespace {

using Eigen::Index;

// ---- aligned growable buffer ----------------------------------------------------------------
class AlignedBuffer {
 public:
  AlignedBuffer() = default;
  AlignedBuffer(const AlignedBuffer&) = delete;
  AlignedBuffer& operator=(const AlignedBuffer&) = delete;
  ~AlignedBuffer() { std::free(data_); }
  void* Get(size_t bytes) {
    if (bytes > capacity_) {
      const size_t rounded = (bytes + 63) / 64 * 64;
      void* p = std::aligned_alloc(64, rounded);
      if (p == nullptr) throw std::bad_alloc();
      std::free(data_);
      data_ = p;
      capacity_ = rounded;
    }
    return data_;
  }

 private:
  void* data_ = nullptr;
  size_t capacity_ = 0;
};

// ---- Eigen backend: Eigen's own GEMM kernel with the blocking buffers of a slot --------------
class EigenBlocking : public Eigen::internal::level3_blocking<float, float> {
 public:
  EigenBlocking(Index rows, Index cols, Index depth, AlignedBuffer& buf) {
    this->m_mc = rows;
    this->m_nc = cols;
    this->m_kc = depth;
    Eigen::internal::computeProductBlockingSizes<float, float, 1, Index>(this->m_kc, this->m_mc,
                                                                         this->m_nc, 1);
    const size_t size_a = static_cast<size_t>(this->m_kc) * std::min(rows, this->m_mc);
    const size_t padded_a = (size_a + 15) / 16 * 16;
    const size_t size_b = static_cast<size_t>(this->m_kc) * std::min(cols, this->m_nc);
    float* base = static_cast<float*>(buf.Get((padded_a + size_b) * sizeof(float)));
    this->m_blockA = base;
    this->m_blockB = base + padded_a;
  }
};

// C (m, n) += A B^T (b_trans) or A B; col-major view C^T (n, m) = B^T-ish * A^T.
void EigenTile(const float* a, int64_t lda, const float* b, int64_t ldb, bool b_trans, float* c,
               int64_t ldc, int64_t m, int64_t n, int64_t k, AlignedBuffer& buf) {
  EigenBlocking blocking(n, m, k, buf);
  if (b_trans) {
    Eigen::internal::general_matrix_matrix_product<Index, float, Eigen::RowMajor, false, float,
                                                   Eigen::ColMajor, false, Eigen::ColMajor,
                                                   1>::run(n, m, k, b, ldb, a, lda, c, 1, ldc, 1.0f,
                                                           blocking, nullptr);
  } else {
    Eigen::internal::general_matrix_matrix_product<Index, float, Eigen::ColMajor, false, float,
                                                   Eigen::ColMajor, false, Eigen::ColMajor,
                                                   1>::run(n, m, k, b, ldb, a, lda, c, 1, ldc, 1.0f,
                                                           blocking, nullptr);
  }
}

// ---- oneDNN backend -------------------------------------------------------------------------
// packed: the inner product on packed bf16 weights (PackedBf16Weight), whose dst must be dense
// (ldc == n; a column tile of a wider C goes through a per-slot tile buffer); else a matmul on
// plain row-major operands.
struct TileKey {
  int64_t m, n, k, lda, ldb, ldc;
  bool b_trans, bf16, accumulate, bias, gelu, packed;
  bool dst_bf16 = false;  // packed, ldc == n only: C is bf16 (the library rounds the results)
  bool operator==(const TileKey&) const = default;
};

// The inner product of a packed tile: src (m, k) dense, weights (n, k) in the kernel's layout,
// dst (m, n) dense. Used by PackedBf16Weight::Pack (m = kPackRows; the layout does not depend on
// m) and by the workspace.
dnnl::inner_product_forward::primitive_desc PackedTileDesc(int64_t m, int64_t n, int64_t k,
                                                           bool bias,
                                                           const dnnl::primitive_attr& attr,
                                                           const dnnl::engine& engine,
                                                           bool dst_bf16 = false) {
  using dt = dnnl::memory::data_type;
  using tag = dnnl::memory::format_tag;
  const dnnl::memory::desc src({m, k}, dt::bf16, tag::nc);
  const dnnl::memory::desc wei({n, k}, dt::bf16, tag::any);
  const dnnl::memory::desc dst({m, n}, dst_bf16 ? dt::bf16 : dt::f32, tag::nc);
  const auto kind = dnnl::prop_kind::forward_inference;
  if (bias) {
    const dnnl::memory::desc b({n}, dt::f32, tag::x);
    return dnnl::inner_product_forward::primitive_desc(
        dnnl::inner_product_forward::desc(kind, src, wei, b, dst), attr, engine);
  }
  return dnnl::inner_product_forward::primitive_desc(
      dnnl::inner_product_forward::desc(kind, src, wei, dst), attr, engine);
}

// The row count PackedBf16Weight::Pack asks the layout for (any m gives the same one).
constexpr int64_t kPackRows = 256;

// Whether the layout `full` that the inner product asks for a weight of n = whole tiles
// output rows is the packed tiles (`tile`: the layout of one kTileCols-row tile) laid end to end,
// so that a run of consecutive packed tiles is that weight, packed. True when the two have the
// same blocking, the output dimension's blocks outermost. oneDNN 2.6.3's brgemm bf16 layout
// (AB8b64a2b: blocks of 64 output rows) is; a layout that is not keeps to column tiles.
bool TilesConcatenate(const dnnl::memory::desc& full, const dnnl::memory::desc& tile, int64_t n) {
  const dnnl_memory_desc_t& f = full.data;
  const dnnl_memory_desc_t& t = tile.data;
  if (f.format_kind != dnnl_blocked || t.format_kind != dnnl_blocked || f.offset0 != 0 ||
      t.offset0 != 0 || n % kTileCols != 0 || t.padded_dims[0] != kTileCols ||
      f.padded_dims[1] != t.padded_dims[1]) {
    return false;
  }
  const dnnl_blocking_desc_t& fb = f.format_desc.blocking;
  const dnnl_blocking_desc_t& tb = t.format_desc.blocking;
  if (fb.inner_nblks != tb.inner_nblks || fb.strides[0] != tb.strides[0] ||
      fb.strides[1] != tb.strides[1]) {
    return false;
  }
  int64_t out_block = 1;
  for (int i = 0; i < fb.inner_nblks; ++i) {
    if (fb.inner_blks[i] != tb.inner_blks[i] || fb.inner_idxs[i] != tb.inner_idxs[i]) return false;
    if (fb.inner_idxs[i] == 0) out_block *= fb.inner_blks[i];
  }
  if (kTileCols % out_block != 0) return false;
  const size_t tile_bytes = tile.get_size();
  return tile_bytes == sizeof(Bf16) * static_cast<size_t>(kTileCols / out_block * tb.strides[0]) &&
         full.get_size() == static_cast<size_t>(n / kTileCols) * tile_bytes;
}

// One primitive (created once per key) and, per pool slot, its memory objects.
struct OneDnnEntry {
  TileKey key;
  dnnl::primitive prim;
  // packed, n a multiple of kTileCols: its weight is kernel-ready as consecutive packed tiles
  // (TilesConcatenate), so the product may run whole-width on them.
  bool tiles_concatenate = false;
  size_t tile_bytes = 0;  // one packed tile's layout, when tiles_concatenate
  dnnl::memory::desc src_md, wei_md, dst_md, bias_md, scratch_md;
  size_t scratch_bytes = 0;
  // The memory descriptors of a matmul or inner-product primitive descriptor.
  template <typename Pd>
  void TakeDescs(const Pd& pd) {
    src_md = pd.src_desc();
    wei_md = pd.weights_desc();
    dst_md = pd.dst_desc();
    if (key.bias) bias_md = pd.bias_desc();
    scratch_md = pd.scratchpad_desc();
    scratch_bytes = scratch_md.get_size();
  }
  struct Slot {
    bool ready = false;
    dnnl::memory src, wei, dst, bias, scratch;
  };
  std::vector<Slot> slots;
};

}  // namespace

struct GemmWorkspace::Impl {
  Impl(int threads, GemmBackend b)
      : backend(b),
        pool(threads),
        engine(dnnl::engine::kind::cpu, 0),
        slot_buffers(threads),
        slot_scratch(threads),
        slot_tile(threads) {
    for (int s = 0; s < threads; ++s) streams.emplace_back(engine);
    entries.reserve(64);
  }
  GemmBackend backend;
  std::atomic<int64_t> library_calls{0};
  IntraOpPool pool;
  dnnl::engine engine;
  std::vector<dnnl::stream> streams;        // one per slot
  std::vector<AlignedBuffer> slot_buffers;  // Eigen packing buffers, one per slot
  std::vector<AlignedBuffer> slot_scratch;  // oneDNN scratchpads, one per slot
  std::vector<AlignedBuffer> slot_tile;     // packed tiles' dst, one per slot
  AlignedBuffer bf16_x;                     // X rounded to bf16 (Dense, kBf16)
  AlignedBuffer f32_y;  // a bf16 Dense's fp32 result before its rounding (column tiles)
  std::vector<std::unique_ptr<OneDnnEntry>> entries;  // guarded: creation only on slot 0 ...
  std::mutex entries_mu;                              // ... or under this mutex

  OneDnnEntry& Entry(const TileKey& key) {
    std::lock_guard<std::mutex> lock(entries_mu);
    for (auto& e : entries) {
      if (e->key == key) return *e;
    }
    entries.push_back(Create(key));
    return *entries.back();
  }

  std::unique_ptr<OneDnnEntry> Create(const TileKey& key) {
    using dt = dnnl::memory::data_type;
    dnnl::primitive_attr attr;
    attr.set_scratchpad_mode(dnnl::scratchpad_mode::user);
    dnnl::post_ops po;
    if (key.accumulate) po.append_sum(1.0f);
    if (key.gelu) po.append_eltwise(1.0f, dnnl::algorithm::eltwise_gelu_erf, 0.0f, 0.0f);
    attr.set_post_ops(po);
    auto e = std::make_unique<OneDnnEntry>();
    e->key = key;
    if (key.packed) {
      const auto pd = PackedTileDesc(key.m, key.n, key.k, key.bias, attr, engine, key.dst_bf16);
      e->prim = dnnl::inner_product_forward(pd);
      e->TakeDescs(pd);
      if (key.n > kTileCols && key.n % kTileCols == 0) {
        const dnnl::memory::desc tile =
            PackedTileDesc(kPackRows, kTileCols, key.k, key.bias, attr, engine).weights_desc();
        e->tiles_concatenate = TilesConcatenate(e->wei_md, tile, key.n);
        e->tile_bytes = tile.get_size();
      }
    } else {
      const dt in = key.bf16 ? dt::bf16 : dt::f32;
      const dnnl::memory::desc a({key.m, key.k}, in, {key.lda, 1});
      const dnnl::memory::desc b = key.b_trans
                                       ? dnnl::memory::desc({key.k, key.n}, in, {1, key.ldb})
                                       : dnnl::memory::desc({key.k, key.n}, in, {key.ldb, 1});
      const dnnl::memory::desc c({key.m, key.n}, dt::f32, {key.ldc, 1});
      dnnl::matmul::primitive_desc pd;
      if (key.bias) {
        const dnnl::memory::desc bias({1, key.n}, dt::f32, {key.n, 1});
        pd = dnnl::matmul::primitive_desc(dnnl::matmul::desc(a, b, bias, c), attr, engine);
      } else {
        pd = dnnl::matmul::primitive_desc(dnnl::matmul::desc(a, b, c), attr, engine);
      }
      e->prim = dnnl::matmul(pd);
      e->TakeDescs(pd);
    }
    e->slots.resize(streams.size());
    return e;
  }

  void Run(const TileKey& key, const void* a, const void* b, float* c, const float* bias,
           int slot) {
    Execute(Entry(key), a, b, c, bias, slot);
  }

  // c: float, or Bf16 for a key with dst_bf16.
  void Execute(OneDnnEntry& e, const void* a, const void* b, void* c, const float* bias, int slot) {
    const TileKey& key = e.key;
    OneDnnEntry::Slot& s = e.slots[slot];
    if (!s.ready) {
      s.src = dnnl::memory(e.src_md, engine, DNNL_MEMORY_NONE);
      s.wei = dnnl::memory(e.wei_md, engine, DNNL_MEMORY_NONE);
      s.dst = dnnl::memory(e.dst_md, engine, DNNL_MEMORY_NONE);
      if (key.bias) s.bias = dnnl::memory(e.bias_md, engine, DNNL_MEMORY_NONE);
      s.scratch = dnnl::memory(e.scratch_md, engine, DNNL_MEMORY_NONE);
      s.ready = true;
    }
    // The inner product writes a dense (m, n) dst: a column tile of a wider C goes to a
    // contiguous buffer first, copied into C below.
    const bool copy = key.packed && key.ldc != key.n;
    LODGE_CHECK(!(copy && key.dst_bf16), "bf16 dst of a column tile");
    void* dst = copy ? slot_tile[slot].Get(sizeof(float) * static_cast<size_t>(key.m * key.n)) : c;
    s.src.set_data_handle(const_cast<void*>(a));
    s.wei.set_data_handle(const_cast<void*>(b));
    s.dst.set_data_handle(dst);
    s.scratch.set_data_handle(slot_scratch[slot].Get(std::max<size_t>(e.scratch_bytes, 64)));
    dnnl_exec_arg_t args[5] = {{DNNL_ARG_SRC, s.src.get()},
                               {DNNL_ARG_WEIGHTS, s.wei.get()},
                               {DNNL_ARG_DST, s.dst.get()},
                               {DNNL_ARG_SCRATCHPAD, s.scratch.get()},
                               {DNNL_ARG_BIAS, nullptr}};
    int nargs = 4;
    if (key.bias) {
      s.bias.set_data_handle(const_cast<float*>(bias));
      args[4].memory = s.bias.get();
      nargs = 5;
    }
    const dnnl_status_t st = dnnl_primitive_execute(e.prim.get(), streams[slot].get(), nargs, args);
    LODGE_CHECK(st == dnnl_success, "oneDNN %s %ldx%ldx%ld failed: status %d",
                key.packed ? "inner product" : "matmul", static_cast<long>(key.m),
                static_cast<long>(key.n), static_cast<long>(key.k), static_cast<int>(st));
    if (copy) {
      float* cf = static_cast<float*>(c);
      const float* tile = static_cast<const float*>(dst);
      for (int64_t r = 0; r < key.m; ++r) {
        std::memcpy(cf + r * key.ldc, tile + r * key.n, sizeof(float) * static_cast<size_t>(key.n));
      }
    }
  }
};

namespace {

// One column tile [n0, n0 + nt) of C (+)= A op(B) [+ bias] [GELU] on `slot`.
struct TileJob {
  const void* a;
  int64_t lda;
  const void* b;
  int64_t ldb;
  bool b_trans, bf16;
  float* c;
  int64_t ldc, m, n, k;
  bool accumulate;
  const float* bias;
  bool gelu;
  const PackedBf16Weight* packed = nullptr;  // Dense bf16 with packed weights
  int64_t packed_tile0 = 0;
};

void ZeroRows(float* c, int64_t ldc, int64_t m, int64_t n) {
  for (int64_t r = 0; r < m; ++r) std::memset(c + r * ldc, 0, sizeof(float) * n);
}

// tile_cols: kTileCols, or j.n for a product run whole on one slot.
void RunTile(const TileJob& j, int64_t tile, int64_t tile_cols, GemmWorkspace::Impl& impl,
             int slot) {
  const int64_t n0 = tile * tile_cols;
  const int64_t nt = std::min(tile_cols, j.n - n0);
  const size_t es = j.bf16 ? sizeof(Bf16) : sizeof(float);
  const void* b = static_cast<const char*>(j.b) + es * (j.b_trans ? n0 * j.ldb : n0);
  if (j.packed != nullptr) b = j.packed->tile(j.packed_tile0 + tile);
  float* c = j.c + n0;
  const float* bias = j.bias != nullptr ? j.bias + n0 : nullptr;
  impl.library_calls.fetch_add(1, std::memory_order_relaxed);
  if (impl.backend == GemmBackend::kOneDnn) {
    const TileKey key{
        j.m,       nt,     j.k,          j.lda,           j.ldb,  j.ldc,
        j.b_trans, j.bf16, j.accumulate, bias != nullptr, j.gelu, j.packed != nullptr};
    impl.Run(key, j.a, b, c, bias, slot);
    return;
  }
  LODGE_CHECK(!j.bf16, "bf16 GEMM needs the oneDNN backend");
  // Eigen: C = bias rows (or 0) unless accumulating, then C += A op(B), then GELU.
  if (!j.accumulate) {
    if (bias != nullptr) {
      for (int64_t r = 0; r < j.m; ++r) std::memcpy(c + r * j.ldc, bias, sizeof(float) * nt);
    } else {
      ZeroRows(c, j.ldc, j.m, nt);
    }
  } else {
    LODGE_CHECK(bias == nullptr, "accumulate with bias");
  }
  const float* a = static_cast<const float*>(j.a);
  const float* bf = static_cast<const float*>(b);
  EigenTile(a, j.lda, bf, j.ldb, j.b_trans, c, j.ldc, j.m, nt, j.k, impl.slot_buffers[slot]);
  if (j.gelu) {
    for (int64_t r = 0; r < j.m; ++r) GeluInPlace(c + r * j.ldc, nt);
  }
}

// Rows per pool task of Dense's bf16 input conversion.
constexpr int64_t kConvertRowBlock = 32;

// Rows per library call of a whole-width packed bf16 Dense (PackedRows). Measured with
// oneDNN 2.6.3's brgemm at 256 x {512, 1024, 1536} x 512 (1 thread, Zen 5): 64 rows 458-466
// GFLOP/s, 32 rows 428-442, 128-column tiles with their copy into y 435-455.
constexpr int64_t kPackedRowBlock = 64;

// Rows per pool task of a DenseBf16Rows prologue that runs on its own (column tiles).
constexpr int64_t kPrologueRowBlock = 16;

int64_t NumTiles(int64_t n) { return (n + kTileCols - 1) / kTileCols; }

// Products with fewer rows (the cross-attention tail's K/V: 2-3 rows) run their tiles on the
// calling thread instead of the pool.
constexpr int64_t kInlineRows = 16;

void RunJob(const TileJob& j, GemmWorkspace& ws, int slot /* -1: spread over the pool */) {
  if (j.m == 0 || j.n == 0) return;
  if (j.k == 0) {
    if (!j.accumulate) ZeroRows(j.c, j.ldc, j.m, j.n);
    return;
  }
  GemmWorkspace::Impl& impl = ws.impl();
  if (slot >= 0) {  // one library call: on one slot whatever the thread count
    RunTile(j, 0, j.n, impl, slot);
    return;
  }
  if (j.m < kInlineRows) {  // the same tiles, on the caller: a hand-off costs more than they do
    for (int64_t t = 0; t < NumTiles(j.n); ++t) RunTile(j, t, kTileCols, impl, 0);
    return;
  }
  impl.pool.Run(static_cast<int>(NumTiles(j.n)),
                [&](int t, int s) { RunTile(j, t, kTileCols, impl, s); });
}

TileJob Plain(const float* a, int64_t lda, const float* b, int64_t ldb, bool b_trans, float* c,
              int64_t ldc, int64_t m, int64_t n, int64_t k, bool accumulate) {
  return TileJob{a, lda, b, ldb,        b_trans, false, c,       ldc,
                 m, n,   k, accumulate, nullptr, false, nullptr, 0};
}

void CheckDims(int64_t lda, int64_t ldb, int64_t ldc, int64_t m, int64_t n, int64_t k,
               bool b_trans) {
  LODGE_CHECK(m >= 0 && n >= 0 && k >= 0 && lda >= k && ldb >= (b_trans ? k : n) && ldc >= n,
              "GEMM dims m=%ld n=%ld k=%ld lda=%ld ldb=%ld ldc=%ld", static_cast<long>(m),
              static_cast<long>(n), static_cast<long>(k), static_cast<long>(lda),
              static_cast<long>(ldb), static_cast<long>(ldc));
}

}  // namespace

const char* PrecisionName(Precision p) { return p == Precision::kBf16 ? "bf16" : "fp32"; }

StatusOr<Precision> ParsePrecision(const std::string& name) {
  if (name == "fp32") return Precision::kFp32;
  if (name == "bf16") return Precision::kBf16;
  return InvalidArgumentError("precision '" + name + "' is not fp32 or bf16");
}

const char* GemmBackendName(GemmBackend b) {
  switch (b) {
    case GemmBackend::kOneDnn:
      return "onednn";
    case GemmBackend::kEigen:
      return "eigen";
  }
  return "?";
}

StatusOr<GemmBackend> ParseGemmBackend(const std::string& name) {
  if (name == "onednn") return GemmBackend::kOneDnn;
  if (name == "eigen") return GemmBackend::kEigen;
  return InvalidArgumentError("GEMM backend '" + name + "' is not onednn or eigen");
}

namespace {
const char* OneDnnIsaName(dnnl_cpu_isa_t isa) {
  switch (isa) {
    case dnnl_cpu_isa_sse41:
      return "sse41";
    case dnnl_cpu_isa_avx:
      return "avx";
    case dnnl_cpu_isa_avx2:
      return "avx2";
    case dnnl_cpu_isa_avx2_vnni:
      return "avx2_vnni";
    case dnnl_cpu_isa_avx512_core:
      return "avx512_core";
    case dnnl_cpu_isa_avx512_core_vnni:
      return "avx512_core_vnni";
    case dnnl_cpu_isa_avx512_core_bf16:
      return "avx512_core_bf16";
    case dnnl_cpu_isa_avx512_core_amx:
      return "avx512_core_amx";
    default:
      return "other";
  }
}
}  // namespace

GemmInfo DescribeGemm(Precision precision, GemmBackend backend) {
  GemmInfo info;
  info.backend = GemmBackendName(backend);
  info.precision = PrecisionName(precision);
  switch (backend) {
    case GemmBackend::kOneDnn: {
      const dnnl_version_t* v = dnnl_version();
      info.version = std::to_string(v->major) + "." + std::to_string(v->minor) + "." +
                     std::to_string(v->patch);
      info.isa = OneDnnIsaName(dnnl_get_effective_cpu_isa());
      break;
    }
    case GemmBackend::kEigen:
      info.version = std::to_string(EIGEN_WORLD_VERSION) + "." +
                     std::to_string(EIGEN_MAJOR_VERSION) + "." +
                     std::to_string(EIGEN_MINOR_VERSION);
      info.isa = Eigen::SimdInstructionSetsInUse();
      break;
  }
  return info;
}

std::string GemmFingerprint(Precision precision, GemmBackend backend) {
  const GemmInfo i = DescribeGemm(precision, backend);
  return i.backend + "-" + i.version + "/" + i.isa + "/" + i.precision;
}

Status CheckPrecisionSupported(Precision precision, GemmBackend backend) {
  if (precision == Precision::kFp32) return OkStatus();
  const GemmInfo info = DescribeGemm(precision, backend);
  const std::string what = std::string("precision ") + PrecisionName(precision) + " is not " +
                           "available with " + info.backend + " " + info.version + " on this " +
                           "CPU (kernel ISA " + info.isa + ")";
  if (backend != GemmBackend::kOneDnn) return InvalidArgumentError(what + ": use fp32");
  try {  // the smallest bf16 matmul: creating its primitive descriptor fails where unsupported
    using dt = dnnl::memory::data_type;
    const dnnl::engine engine(dnnl::engine::kind::cpu, 0);
    const dnnl::memory::desc a({1, 1}, dt::bf16, {1, 1});
    const dnnl::memory::desc c({1, 1}, dt::f32, {1, 1});
    const dnnl::matmul::primitive_desc pd(dnnl::matmul::desc(a, a, c), engine);
  } catch (const dnnl::error&) {
    return InvalidArgumentError(what + " (oneDNN has no bf16 matmul below AVX-512): use fp32");
  }
  return OkStatus();
}

void PinLibraryThreadsToOne() { omp_set_num_threads(1); }

GemmWorkspace::GemmWorkspace(int threads, GemmBackend backend)
    : impl_(std::make_unique<Impl>(std::max(1, threads), backend)) {
  PinLibraryThreadsToOne();
}
GemmWorkspace::GemmWorkspace(GemmWorkspace&& other) noexcept = default;
GemmWorkspace& GemmWorkspace::operator=(GemmWorkspace&& other) noexcept = default;
GemmWorkspace::~GemmWorkspace() = default;
int GemmWorkspace::threads() const { return impl_->pool.threads(); }
GemmBackend GemmWorkspace::backend() const { return impl_->backend; }
int64_t GemmWorkspace::library_calls() const { return impl_->library_calls.load(); }
IntraOpPool& GemmWorkspace::pool() { return impl_->pool; }

void GemmABt(const float* a, int64_t lda, const float* b, int64_t ldb, float* c, int64_t ldc,
             int64_t m, int64_t n, int64_t k, bool accumulate, GemmWorkspace& ws) {
  CheckDims(lda, ldb, ldc, m, n, k, true);
  RunJob(Plain(a, lda, b, ldb, true, c, ldc, m, n, k, accumulate), ws, -1);
}

void GemmAB(const float* a, int64_t lda, const float* b, int64_t ldb, float* c, int64_t ldc,
            int64_t m, int64_t n, int64_t k, bool accumulate, GemmWorkspace& ws) {
  CheckDims(lda, ldb, ldc, m, n, k, false);
  RunJob(Plain(a, lda, b, ldb, false, c, ldc, m, n, k, accumulate), ws, -1);
}

void GemmABtInSlot(const float* a, int64_t lda, const float* b, int64_t ldb, float* c, int64_t ldc,
                   int64_t m, int64_t n, int64_t k, bool accumulate, GemmWorkspace& ws, int slot) {
  CheckDims(lda, ldb, ldc, m, n, k, true);
  RunJob(Plain(a, lda, b, ldb, true, c, ldc, m, n, k, accumulate), ws, slot);
}

void GemmABInSlot(const float* a, int64_t lda, const float* b, int64_t ldb, float* c, int64_t ldc,
                  int64_t m, int64_t n, int64_t k, bool accumulate, GemmWorkspace& ws, int slot) {
  CheckDims(lda, ldb, ldc, m, n, k, false);
  RunJob(Plain(a, lda, b, ldb, false, c, ldc, m, n, k, accumulate), ws, slot);
}

void GemmABtInSlot(const Bf16* a, int64_t lda, const Bf16* b, int64_t ldb, float* c, int64_t ldc,
                   int64_t m, int64_t n, int64_t k, GemmWorkspace& ws, int slot) {
  CheckDims(lda, ldb, ldc, m, n, k, true);
  RunJob(TileJob{a, lda, b, ldb, true, true, c, ldc, m, n, k, false, nullptr, false, nullptr, 0},
         ws, slot);
}

void GemmABInSlot(const Bf16* a, int64_t lda, const Bf16* b, int64_t ldb, float* c, int64_t ldc,
                  int64_t m, int64_t n, int64_t k, GemmWorkspace& ws, int slot) {
  CheckDims(lda, ldb, ldc, m, n, k, false);
  RunJob(TileJob{a, lda, b, ldb, false, true, c, ldc, m, n, k, false, nullptr, false, nullptr, 0},
         ws, slot);
}

namespace {

// A bf16 Dense on packed weights, whole-width: one library call per kPackedRowBlock rows, dst
// straight into y or yb, each block's rows of x rounded to bf16 by the task that multiplies
// them (or read from xb as they are). The blocks depend only on m. Plan fails where the packed
// tiles are not the whole weight's kernel layout (OneDnnEntry::tiles_concatenate) or y is not
// dense: DenseBf16 then runs column tiles.
struct PackedRows {
  OneDnnEntry* full = nullptr;  // the primitive of a whole block
  OneDnnEntry* tail = nullptr;  // ... and of the last one (== full when m is whole blocks)
  const void* weight = nullptr;
  int64_t block = 0;

  bool Plan(const DenseJob& j, int64_t m, GemmWorkspace::Impl& impl) {
    const DenseWeight& w = j.w;
    if (w.packed == nullptr || impl.backend != GemmBackend::kOneDnn || m <= 0 || w.in <= 0 ||
        (j.yb == nullptr && j.ldy != w.out) || w.out % kTileCols != 0 || w.out == kTileCols) {
      return false;
    }
    block = std::min(m, kPackedRowBlock);
    const int64_t last = m - (m - 1) / block * block;  // rows of the last block
    auto key = [&](int64_t rows) {
      TileKey k{rows,   w.out, w.in, w.in, w.in, w.out, true, true, false, j.bias != nullptr,
                j.gelu, true};
      k.dst_bf16 = j.yb != nullptr;
      return k;
    };
    full = &impl.Entry(key(block));
    tail = last == block ? full : &impl.Entry(key(last));
    const int64_t tiles = w.out / kTileCols;
    const auto* first = static_cast<const uint8_t*>(w.packed->tile(w.packed_tile0));
    const auto* end = static_cast<const uint8_t*>(w.packed->tile(w.packed_tile0 + tiles - 1));
    weight = first;
    return full->tiles_concatenate && tail->tiles_concatenate &&
           end - first == static_cast<std::ptrdiff_t>((tiles - 1) * full->tile_bytes);
  }

  // Rows [r0, r1) (one block); x_scratch: (m, in) for x's rounding.
  void Run(const DenseJob& j, int64_t r0, int64_t r1, Bf16* x_scratch, GemmWorkspace::Impl& impl,
           int slot) const {
    const int64_t in = j.w.in;
    const Bf16* a = j.xb != nullptr ? j.xb + r0 * in : x_scratch + r0 * in;
    if (j.xb == nullptr) {
      for (int64_t r = r0; r < r1; ++r) ConvertToBf16(j.x + r * j.ldx, in, x_scratch + r * in);
    }
    void* c = j.yb != nullptr ? static_cast<void*>(j.yb + r0 * j.w.out) : j.y + r0 * j.ldy;
    impl.Execute(r1 - r0 == block ? *full : *tail, a, weight, c, j.bias, slot);
  }
};

// DenseBf16's column tiles (x rounded first unless given so, the fp32 result rounded after
// when the output is bf16).
void DenseBf16Tiles(const DenseJob& j, int64_t m, Bf16* x_scratch, GemmWorkspace& ws) {
  GemmWorkspace::Impl& impl = ws.impl();
  const DenseWeight& w = j.w;
  const bool packed = w.packed != nullptr && impl.backend == GemmBackend::kOneDnn;
  const int64_t in = w.in, out = w.out;
  const Bf16* xb = j.xb;
  if (xb == nullptr) {
    ws.pool().ForRowBlocks(m, kConvertRowBlock, [&](int64_t r0, int64_t r1, int) {
      for (int64_t r = r0; r < r1; ++r) ConvertToBf16(j.x + r * j.ldx, in, x_scratch + r * in);
    });
    xb = x_scratch;
  }
  float* c = j.y;
  int64_t ldc = j.ldy;
  if (j.yb != nullptr) {
    c = static_cast<float*>(impl.f32_y.Get(sizeof(float) * m * out + 64));
    ldc = out;
  }
  RunJob(TileJob{xb, in, w.bf16, in, true, true, c, ldc, m, out, in, false, j.bias, j.gelu,
                 packed ? w.packed : nullptr, w.packed_tile0},
         ws, -1);
  if (j.yb != nullptr) {
    ws.pool().ForRowBlocks(m, kConvertRowBlock, [&](int64_t r0, int64_t r1, int) {
      for (int64_t r = r0; r < r1; ++r) ConvertToBf16(c + r * out, out, j.yb + r * out);
    });
  }
}

void CheckPacked(const DenseWeight& w) {
  LODGE_CHECK(
      w.packed->in() == w.in && w.packed_tile0 >= 0 &&
          (w.packed_tile0 * kTileCols + w.out == w.packed->out() || w.out % kTileCols == 0) &&
          w.packed_tile0 * kTileCols + w.out <= w.packed->out(),
      "Dense: packed weight (%ld, %ld) from tile %ld does not hold (%ld, %ld)",
      static_cast<long>(w.packed->out()), static_cast<long>(w.packed->in()),
      static_cast<long>(w.packed_tile0), static_cast<long>(w.out), static_cast<long>(w.in));
}

}  // namespace

void Dense(const float* x, int64_t ldx, const DenseWeight& w, const float* bias, bool gelu,
           Precision precision, float* y, int64_t ldy, int64_t m, GemmWorkspace& ws) {
  if (precision == Precision::kBf16) {
    DenseBf16(x, ldx, nullptr, w, bias, gelu, y, ldy, nullptr, m, ws);
    return;
  }
  CheckDims(ldx, w.in, ldy, m, w.out, w.in, true);
  RunJob(TileJob{x, ldx, w.f32, w.in, true, false, y, ldy, m, w.out, w.in, false, bias, gelu,
                 nullptr, 0},
         ws, -1);
}

void DenseBf16(const float* x, int64_t ldx, const Bf16* xb, const DenseWeight& w, const float* bias,
               bool gelu, float* y, int64_t ldy, Bf16* yb, int64_t m, GemmWorkspace& ws) {
  const DenseJob job{x, ldx, xb, w, bias, gelu, y, ldy, yb};
  DenseBf16Rows(&job, 1, m, RowPrologue{}, ws);
}

void DenseBf16Rows(const DenseJob* jobs, int num_jobs, int64_t m, const RowPrologue& prologue,
                   GemmWorkspace& ws) {
  constexpr int kMaxJobs = 4;
  LODGE_CHECK(num_jobs >= 1 && num_jobs <= kMaxJobs, "DenseBf16Rows: %d products", num_jobs);
  GemmWorkspace::Impl& impl = ws.impl();
  size_t scratch_elems = 0;
  for (int i = 0; i < num_jobs; ++i) {
    const DenseJob& j = jobs[i];
    const DenseWeight& w = j.w;
    LODGE_CHECK((j.x == nullptr) != (j.xb == nullptr) && (j.y == nullptr) != (j.yb == nullptr),
                "DenseBf16: one input (x or xb) and one output (y or yb)");
    CheckDims(j.x != nullptr ? j.ldx : w.in, w.in, j.y != nullptr ? j.ldy : w.out, m, w.out, w.in,
              true);
    LODGE_CHECK(w.bf16 != nullptr, "Dense: bf16 precision without bf16 weights");
    if (w.packed != nullptr && impl.backend == GemmBackend::kOneDnn) CheckPacked(w);
    if (j.xb == nullptr) scratch_elems += static_cast<size_t>(m * w.in);
  }
  // Each x-input product rounds into its own part of one buffer.
  Bf16* scratch = static_cast<Bf16*>(impl.bf16_x.Get(sizeof(Bf16) * scratch_elems + 64));
  Bf16* x_scratch[kMaxJobs] = {};
  PackedRows plan[kMaxJobs];
  bool rows = true;
  for (int i = 0; i < num_jobs; ++i) {
    x_scratch[i] = scratch;
    if (jobs[i].xb == nullptr) scratch += m * jobs[i].w.in;
    rows = plan[i].Plan(jobs[i], m, impl) && rows;
  }
  if (rows) {  // one pass: each block's prologue, then its rows of every product
    const int64_t block = plan[0].block;
    const int64_t blocks = (m + block - 1) / block;
    impl.library_calls.fetch_add(blocks * num_jobs, std::memory_order_relaxed);
    ws.pool().Run(static_cast<int>(blocks), [&](int b, int slot) {
      const int64_t r0 = b * block;
      const int64_t r1 = std::min(m, r0 + block);
      if (prologue.fn != nullptr) prologue.fn(prologue.ctx, r0, r1);
      for (int i = 0; i < num_jobs; ++i) plan[i].Run(jobs[i], r0, r1, x_scratch[i], impl, slot);
    });
    return;
  }
  if (prologue.fn != nullptr) {
    ws.pool().ForRowBlocks(m, kPrologueRowBlock,
                           [&](int64_t r0, int64_t r1, int) { prologue.fn(prologue.ctx, r0, r1); });
  }
  for (int i = 0; i < num_jobs; ++i) DenseBf16Tiles(jobs[i], m, x_scratch[i], ws);
}

void PackedBf16Weight::Free::operator()(void* p) const { std::free(p); }

PackedBf16Weight PackedBf16Weight::Pack(const Bf16* w, int64_t out, int64_t in) {
  PackedBf16Weight p;
  if (out <= 0 || in <= 0) return p;
  try {
    const dnnl::engine engine(dnnl::engine::kind::cpu, 0);
    dnnl::stream stream(engine);
    dnnl::primitive_attr attr;
    attr.set_scratchpad_mode(dnnl::scratchpad_mode::user);
    const int64_t tiles = NumTiles(out);
    std::vector<dnnl::memory::desc> layouts;
    size_t total = 0;
    for (int64_t t = 0; t < tiles; ++t) {
      const int64_t nt = std::min(kTileCols, out - t * kTileCols);
      const auto pd = PackedTileDesc(kPackRows, nt, in, true, attr, engine);
      if (std::string(pd.impl_info_str()).rfind("brgemm", 0) != 0) return PackedBf16Weight();
      layouts.push_back(pd.weights_desc());
      p.offsets_.push_back(total);
      total += (layouts.back().get_size() + 63) / 64 * 64;
    }
    void* data = std::aligned_alloc(64, std::max<size_t>(total, 64));
    if (data == nullptr) throw std::bad_alloc();
    p.data_.reset(static_cast<uint8_t*>(data));
    for (int64_t t = 0; t < tiles; ++t) {
      const int64_t nt = std::min(kTileCols, out - t * kTileCols);
      using tag = dnnl::memory::format_tag;
      dnnl::memory plain({{nt, in}, dnnl::memory::data_type::bf16, tag::oi}, engine,
                         const_cast<Bf16*>(w + t * kTileCols * in));
      dnnl::memory packed(layouts[static_cast<size_t>(t)], engine,
                          p.data_.get() + p.offsets_[static_cast<size_t>(t)]);
      dnnl::reorder(plain, packed).execute(stream, plain, packed);
    }
    stream.wait();
    p.bytes_ = total;
    p.out_ = out;
    p.in_ = in;
  } catch (const dnnl::error&) {
    return PackedBf16Weight();  // no inner product for it here: Dense uses matmul
  }
  return p;
}

}  // namespace lodge::nn::ops
