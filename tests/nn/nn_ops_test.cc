// Unit tests of the ops layer: the workspace GEMMs against Eigen product expressions (shapes of
// the full-size model, strided head blocks, depth beyond one cache block), softmax, LayerNorm,
// activations, the timestep embedding and rotary against their formulas in double.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "common/base/tensor.h"
#include "common/nn/layers/rotary.h"
#include "common/nn/ops/activations.h"
#include "common/nn/ops/attention.h"
#include "common/nn/ops/film_residual.h"
#include "common/nn/ops/gemm.h"
#include "common/nn/ops/layer_norm.h"
#include "common/nn/ops/sinusoidal.h"
#include "common/nn/ops/softmax.h"

namespace lodge::nn {
namespace {

MatrixRM RandomMatrix(int rows, int cols, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  MatrixRM m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = u(rng);
  return m;
}

double MaxRelDiff(const MatrixRM& a, const MatrixRM& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(1e-30f, b.cwiseAbs().maxCoeff());
}

struct Shape {
  int m, n, k;
};

TEST(Gemm, ABtMatchesEigenProductForModelShapes) {
  ops::GemmWorkspace ws;
  for (const Shape s :
       {Shape{256, 1536, 512}, Shape{256, 512, 1024}, Shape{104, 1026, 64}, Shape{3, 512, 512},
        Shape{1, 7, 5}, Shape{256, 139, 512}, Shape{300, 700, 2048}}) {
    const MatrixRM a = RandomMatrix(s.m, s.k, 1), b = RandomMatrix(s.n, s.k, 2);
    MatrixRM c = RandomMatrix(s.m, s.n, 3);
    const MatrixRM c0 = c;
    ops::GemmABt(a.data(), s.k, b.data(), s.k, c.data(), s.n, s.m, s.n, s.k, false, ws);
    MatrixRM ref = (a.cast<double>() * b.cast<double>().transpose()).cast<float>();
    EXPECT_LT(MaxRelDiff(c, ref), 1e-5) << s.m << "x" << s.n << "x" << s.k;
    c = c0;
    ops::GemmABt(a.data(), s.k, b.data(), s.k, c.data(), s.n, s.m, s.n, s.k, true, ws);
    ref = (c0.cast<double>() + a.cast<double>() * b.cast<double>().transpose()).cast<float>();
    EXPECT_LT(MaxRelDiff(c, ref), 1e-5) << "accumulate " << s.m << "x" << s.n << "x" << s.k;
  }
}

TEST(Gemm, StridedHeadBlocks) {
  // Head 3 of 8 of (L, 512) row-major Q, K, V: column blocks with leading dimension 512.
  ops::GemmWorkspace ws;
  const int l = 256, lm = 259, d = 512, dh = 64, c0 = 3 * dh;
  const MatrixRM q = RandomMatrix(l, d, 4), k = RandomMatrix(lm, d, 5), v = RandomMatrix(lm, d, 6);
  MatrixRM s(l, lm + 5);  // padded leading dimension
  ops::GemmABt(q.data() + c0, d, k.data() + c0, d, s.data(), s.cols(), l, lm, dh, false, ws);
  const MatrixRM ref_s = q.middleCols(c0, dh) * k.middleCols(c0, dh).transpose();
  EXPECT_LT(MaxRelDiff(s.leftCols(lm), ref_s), 1e-5);
  MatrixRM o = MatrixRM::Zero(l, d);
  ops::GemmAB(s.data(), s.cols(), v.data() + c0, d, o.data() + c0, d, l, dh, lm, false, ws);
  const MatrixRM ref_o = s.leftCols(lm) * v.middleCols(c0, dh);
  EXPECT_LT(MaxRelDiff(o.middleCols(c0, dh), ref_o), 1e-5);
  EXPECT_TRUE(o.leftCols(c0).isZero(0.0f));  // other heads untouched
  EXPECT_TRUE(o.rightCols(d - c0 - dh).isZero(0.0f));
}

TEST(Attention, MatchesSoftmaxFormulaWithSplitMemory) {
  ops::GemmWorkspace ws;
  const int lq = 20, l1 = 30, l2 = 3, d = 32, heads = 4, dh = d / heads;
  const MatrixRM q0 = RandomMatrix(lq, d, 7), k = RandomMatrix(l1 + l2, d, 8),
                 v = RandomMatrix(l1 + l2, d, 9);
  MatrixRM q = q0, scores(lq, l1 + l2), out(lq, d);
  ops::MultiHeadAttention(q, k.topRows(l1), v.topRows(l1), k.bottomRows(l2), v.bottomRows(l2),
                          heads, scores, out, ws);
  MatrixRMd ref(lq, d);
  for (int h = 0; h < heads; ++h) {
    MatrixRMd s = q0.middleCols(h * dh, dh).cast<double>() *
                  k.middleCols(h * dh, dh).cast<double>().transpose() / std::sqrt(double{dh});
    for (int r = 0; r < lq; ++r) {
      s.row(r) = (s.row(r).array() - s.row(r).maxCoeff()).exp();
      s.row(r) /= s.row(r).sum();
    }
    ref.middleCols(h * dh, dh) = s * v.middleCols(h * dh, dh).cast<double>();
  }
  EXPECT_LT((out.cast<double>() - ref).cwiseAbs().maxCoeff(), 1e-6);
}

// Score rows as attention makes them (row lengths 259 = 16 * 16 + 3 and 7: a tail in the lanes),
// with a wide spread so that the exp's whole range [-87, 0] is used and some terms underflow.
MatrixRM SoftmaxInput(int rows, int cols, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> n(0.0f, 12.0f);
  MatrixRM x(rows, cols);
  for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = n(rng);
  return x;
}

constexpr SimdLevel kEveryLevel[] = {SimdLevel::kBaseline, SimdLevel::kAvx2, SimdLevel::kAvx512,
                                     SimdLevel::kAvx512Bf16};

// Against the formula in double on the same float differences x - max (the float subtraction
// is the op's own rounding, as in torch): within 8 ulp of each probability (exp within 2 ulp;
// the float row sum, 16 lanes of up to 17 terms and a 4-level tree, a few more; reciprocal and
// product 1 each; observed <= 5), terms that underflow below 1.7e-38 give 0.
TEST(Softmax, MatchesFormula) {
  for (const int cols : {259, 256, 7, 1}) {
    const MatrixRM x = SoftmaxInput(64, cols, 11);
    MatrixRM p = x;
    ops::SoftmaxRows(p.data(), p.outerStride(), p.rows(), cols);
    double worst_ulps = 0;
    for (Eigen::Index r = 0; r < x.rows(); ++r) {
      const float mx = x.row(r).maxCoeff();
      double sum = 0;
      for (int j = 0; j < cols; ++j) sum += std::exp(double{x(r, j) - mx});
      for (int j = 0; j < cols; ++j) {
        const double ref = std::exp(double{x(r, j) - mx}) / sum;
        if (double{x(r, j) - mx} < -87.0) {
          EXPECT_EQ(p(r, j), 0.0f);
          continue;
        }
        const double ulp = std::ldexp(1.0, std::ilogb(ref) - 23);
        worst_ulps = std::max(worst_ulps, std::abs(p(r, j) - ref) / ulp);
      }
    }
    EXPECT_LE(worst_ulps, 8.0) << cols << " columns";
  }
}

// Every SIMD copy of the kernel this CPU can run gives the same bits (softmax.h), so the
// numerics fingerprint need not name the softmax's ISA.
TEST(Softmax, BitIdenticalAtEverySimdLevel) {
  if (ActiveSimdLevel() == SimdLevel::kBaseline) GTEST_SKIP() << "this CPU has no AVX2";
  const MatrixRM x = SoftmaxInput(40, 259, 12);
  MatrixRM base = x;
  ops::SoftmaxRowsAtLevel(SimdLevel::kBaseline, base.data(), base.outerStride(), base.rows(),
                          base.cols());
  for (const SimdLevel level : kEveryLevel) {
    if (level > ActiveSimdLevel()) continue;
    MatrixRM p = x;
    ops::SoftmaxRowsAtLevel(level, p.data(), p.outerStride(), p.rows(), p.cols());
    EXPECT_EQ(std::memcmp(p.data(), base.data(), sizeof(float) * p.size()), 0)
        << SimdLevelName(level);
  }
}

// The bf16 rounding (softmax.h): every SIMD copy gives the bits of the scalar formula (the
// baseline copy's 7-element tail). The input mixes ties, NaN, infinities, subnormals and a
// length that leaves a tail at every vector width.
TEST(Softmax, Bf16RoundingBitIdenticalAtEverySimdLevel) {
  const MatrixRM x = SoftmaxInput(40, 259, 21);
  std::vector<float> v(x.data(), x.data() + x.size());
  const float special[] = {1.0f + 0x1p-8f, 1.0f + 3 * 0x1p-8f, -2.5f, INFINITY, -INFINITY, NAN,
                           0x1p-130f,      -0x1p-140f,         0.0f,  -0.0f,    65504.0f};
  for (size_t i = 0; i < v.size(); i += 97) v[i] = special[(i / 97) % std::size(special)];
  const int64_t n = static_cast<int64_t>(v.size()) - 7;
  std::vector<ops::Bf16> scalar(n);
  for (int64_t i = 0; i < n; ++i)
    ops::ConvertToBf16AtLevel(SimdLevel::kBaseline, &v[i], 1,
                              &scalar[i]);  // tail path only
  for (const SimdLevel level : kEveryLevel) {
    if (level > ActiveSimdLevel()) continue;
    std::vector<ops::Bf16> out(n);
    ops::ConvertToBf16AtLevel(level, v.data(), n, out.data());
    EXPECT_EQ(out, scalar) << SimdLevelName(level);
  }
}

// The unnormalised softmax of bf16 attention (softmax.h ExpRowsToBf16), against the formula in
// double on the same float differences (x - max) * scale: each exponential within its bf16 rounding
// (half a bf16 ulp: 2^-8 relative, 8 significant bits) plus the exp's 3.5e-6, the row's largest
// exactly 1, terms below -87 exactly 0; 1 / sum within 1e-5 relative (exp error and the float sum).
TEST(Softmax, ExpRowsToBf16MatchesFormula) {
  auto as_float = [](ops::Bf16 b) {
    const uint32_t u = uint32_t{b} << 16;
    float f;
    std::memcpy(&f, &u, sizeof f);
    return f;
  };
  for (const float scale : {1.0f, 0.125f, 0.3f}) {
    for (const int cols : {259, 256, 7, 1}) {
      const MatrixRM x = SoftmaxInput(64, cols, 11);
      MatrixRM scratch = x;
      std::vector<ops::Bf16> e(x.size());
      std::vector<float> inv(x.rows());
      ops::ExpRowsToBf16(scratch.data(), cols, x.rows(), cols, scale, e.data(), cols, inv.data());
      EXPECT_EQ(scratch, x) << "x is read only";
      double worst_exp = 0, worst_inv = 0;
      for (Eigen::Index r = 0; r < x.rows(); ++r) {
        const float mx = x.row(r).maxCoeff();
        double sum = 0;
        for (int j = 0; j < cols; ++j) {
          const double d = double{(x(r, j) - mx) * scale};  // the op's own float roundings
          const double ref = d < -87.0 ? 0.0 : std::exp(d);
          sum += ref;
          const float got = as_float(e[r * cols + j]);
          if (ref == 0.0) {
            EXPECT_EQ(got, 0.0f) << "row " << r << " col " << j;
            continue;
          }
          if (x(r, j) == mx) {
            EXPECT_EQ(got, 1.0f);
          }
          worst_exp = std::max(worst_exp, std::abs(got - ref) / ref);
        }
        worst_inv = std::max(worst_inv, std::abs(inv[r] * sum - 1.0));
      }
      EXPECT_LE(worst_exp, 0x1p-8 + 4e-6) << cols << " columns, scale " << scale;
      EXPECT_LE(worst_inv, 1e-5) << cols << " columns, scale " << scale;
      if (cols > 1) {
        EXPECT_GT(worst_exp, 1e-3) << "the exponentials were rounded to bf16";
      }
    }
  }
}

// ExpRowsToBf16 gives the same bits at every SIMD level, with and without RowPadding::kScratch
// (whose pad columns end as 0 in out).
TEST(Softmax, ExpRowsToBf16BitIdenticalAtEverySimdLevel) {
  for (const int cols : {259, 256, 7}) {
    const int64_t ld = ops::SoftmaxPaddedCols(cols);
    const MatrixRM x = SoftmaxInput(24, cols, 43);
    MatrixRM base_x = x;
    std::vector<ops::Bf16> base(x.size());
    std::vector<float> base_inv(x.rows());
    ops::ExpRowsToBf16AtLevel(SimdLevel::kBaseline, base_x.data(), cols, x.rows(), cols, 0.125f,
                              base.data(), cols, base_inv.data());
    for (const SimdLevel level : kEveryLevel) {
      if (level > ActiveSimdLevel()) continue;
      for (const ops::RowPadding padding : {ops::RowPadding::kNone, ops::RowPadding::kScratch}) {
        MatrixRM p = MatrixRM::Constant(x.rows(), ld, 7.0f);
        p.leftCols(cols) = x;
        std::vector<ops::Bf16> b(x.rows() * ld, 0x1234);
        std::vector<float> inv(x.rows());
        ops::ExpRowsToBf16AtLevel(level, p.data(), ld, x.rows(), cols, 0.125f, b.data(), ld,
                                  inv.data(), padding);
        const bool padded = padding == ops::RowPadding::kScratch;
        for (Eigen::Index r = 0; r < x.rows(); ++r) {
          EXPECT_EQ(std::memcmp(&b[r * ld], &base[r * cols], sizeof(ops::Bf16) * cols), 0)
              << SimdLevelName(level) << " cols " << cols << " row " << r << " padded " << padded;
          EXPECT_EQ(inv[r], base_inv[r]) << SimdLevelName(level) << " cols " << cols;
          for (int64_t c = cols; c < ld && padded; ++c) EXPECT_EQ(b[r * ld + c], 0);
        }
      }
    }
  }
}

// RowPadding::kScratch (softmax.h): the probabilities are the bits of the unpadded kernel at
// every level, and the scratch columns end as 0.
TEST(Softmax, PaddedRowsGiveTheSameBitsAtEverySimdLevel) {
  for (const int cols : {259, 256, 7}) {
    const int64_t ld = ops::SoftmaxPaddedCols(cols);
    const MatrixRM x = SoftmaxInput(24, cols, 41);
    MatrixRM ref = x;
    ops::SoftmaxRowsAtLevel(SimdLevel::kBaseline, ref.data(), cols, x.rows(), cols);
    for (const SimdLevel level : kEveryLevel) {
      if (level > ActiveSimdLevel()) continue;
      MatrixRM p = MatrixRM::Constant(x.rows(), ld, 7.0f);
      p.leftCols(cols) = x;
      ops::SoftmaxRowsAtLevel(level, p.data(), ld, x.rows(), cols, ops::RowPadding::kScratch);
      for (Eigen::Index r = 0; r < x.rows(); ++r) {
        EXPECT_EQ(std::memcmp(p.row(r).data(), ref.row(r).data(), sizeof(float) * cols), 0)
            << SimdLevelName(level) << " cols " << cols << " row " << r;
        for (int64_t c = cols; c < ld; ++c) EXPECT_EQ(p(r, c), 0.0f);
      }
    }
  }
  MatrixRM narrow = SoftmaxInput(2, 259, 42);  // no room for the padding: refused
  EXPECT_DEATH(ops::SoftmaxRows(narrow.data(), 259, 2, 259, ops::RowPadding::kScratch),
               "need ld >= 272");
}

// A sweep over the float bit patterns (every 4099th, so every exponent and many mantissas;
// both signs, infinities, NaNs, subnormals), each alone and next to normal neighbours: every
// level's conversion gives RoundBf16's bits (the AVX512-BF16 instruction's subnormal inputs
// go through the integer path); the same for the scaled conversion.
TEST(Softmax, Bf16ConversionSweepBitIdenticalAtEverySimdLevel) {
  std::vector<float> v;
  for (uint64_t bits = 0; bits < (uint64_t{1} << 32); bits += 4099) {
    const uint32_t u = static_cast<uint32_t>(bits);
    float f;
    std::memcpy(&f, &u, sizeof f);
    v.push_back(f);
  }
  for (uint32_t u = 1; u < 0x00800000u; u = u * 3 + 1) {  // subnormals of every magnitude
    for (const uint32_t sign : {0u, 0x80000000u}) {
      const uint32_t w = u | sign;
      float f;
      std::memcpy(&f, &w, sizeof f);
      v.push_back(f);
    }
  }
  const int64_t n = static_cast<int64_t>(v.size());
  std::vector<ops::Bf16> scalar(n);
  for (int64_t i = 0; i < n; ++i)
    ops::ConvertToBf16AtLevel(SimdLevel::kBaseline, &v[i], 1, &scalar[i]);
  for (const SimdLevel level : kEveryLevel) {
    if (level > ActiveSimdLevel()) continue;
    std::vector<ops::Bf16> out(n);
    ops::ConvertToBf16AtLevel(level, v.data(), n, out.data());
    int64_t mismatches = 0;
    for (int64_t i = 0; i < n; ++i) mismatches += out[i] != scalar[i];
    EXPECT_EQ(mismatches, 0) << SimdLevelName(level) << " of " << n;
  }
  // ConvertScaledToBf16: bf16 of the float product, at every level.
  for (const float scale : {0.125f, 0.3f}) {
    std::vector<float> scaled(v);
    for (float& f : scaled) f *= scale;
    std::vector<ops::Bf16> ref(n);
    for (int64_t i = 0; i < n; ++i)
      ops::ConvertToBf16AtLevel(SimdLevel::kBaseline, &scaled[i], 1, &ref[i]);
    for (const SimdLevel level : kEveryLevel) {
      if (level > ActiveSimdLevel()) continue;
      std::vector<ops::Bf16> out(n);
      ops::ConvertScaledToBf16AtLevel(level, v.data(), n, scale, out.data());
      int64_t mismatches = 0;
      for (int64_t i = 0; i < n; ++i) mismatches += out[i] != ref[i];
      EXPECT_EQ(mismatches, 0) << SimdLevelName(level) << " scale " << scale;
    }
  }
}

// The FiLM residual (ops/film_residual.h): the formula's float operations in their order, and
// the same bits at every SIMD level (a row length with a tail at every width, strided rows).
// ConvertScaledRowsToBf16: row r scaled by its own factor, the bits of ConvertScaledToBf16 on
// that row (strided rows of 67 floats: a tail at every vector width).
TEST(Softmax, ConvertScaledRowsIsTheScaledConversionOfEachRow) {
  const MatrixRM x = SoftmaxInput(9, 80, 51);
  const float scale[9] = {1.0f, 0.5f, 3.0f, 1e-3f, 7.25f, 1.0f / 3.0f, 2.0f, 0.1f, 100.0f};
  std::vector<ops::Bf16> got(9 * 70, 0x5555), ref(9 * 70, 0x5555);
  ops::ConvertScaledRowsToBf16(x.data(), 80, 9, 67, scale, got.data(), 70);
  for (int r = 0; r < 9; ++r) ops::ConvertScaledToBf16(x.row(r).data(), 67, scale[r], &ref[r * 70]);
  EXPECT_EQ(got, ref);
}

TEST(FilmResidual, MatchesFormulaBitIdenticalAtEverySimdLevel) {
  const int rows = 5, dim = 523, stride = 530;
  const MatrixRM h0 = RandomMatrix(rows, stride, 51) * 3.0f, y = RandomMatrix(rows, stride, 52);
  const MatrixRM scale = RandomMatrix(1, dim, 53), shift = RandomMatrix(1, dim, 54);
  MatrixRM ref = h0;
  for (int r = 0; r < rows; ++r) {
    for (int i = 0; i < dim; ++i) {
      volatile float scaled = (scale(0, i) + 1.0f) * y(r, i);  // volatile: never an FMA
      volatile float sum = scaled + shift(0, i);
      ref(r, i) = h0(r, i) + sum;
    }
  }
  for (const SimdLevel level : kEveryLevel) {
    if (level > ActiveSimdLevel()) continue;
    MatrixRM h = h0;
    ops::FilmResidualRowsAtLevel(level, h.data(), stride, y.data(), stride, scale.data(),
                                 shift.data(), rows, dim);
    EXPECT_EQ(std::memcmp(h.data(), ref.data(), sizeof(float) * h.size()), 0)
        << SimdLevelName(level);
  }
}

// bf16 attention (ops/attention.h): Q, K, V and the probabilities rounded to 8 significant
// bits, fp32 accumulation. Against the fp32 op on unit-range operands at the full-size
// cross-attention shape: each output is a convex combination of V rows, so the error is a few
// bf16 roundings of |v| <= 1 (2^-8 each); and the same bits for 1 and 3 threads.
TEST(Attention, Bf16IsCloseToFp32AndThreadInvariant) {
  const int lq = 256, l1 = 256, l2 = 3, d = 512, heads = 8;
  const MatrixRM q0 = RandomMatrix(lq, d, 13), k = RandomMatrix(l1 + l2, d, 14) * 4.0f,
                 v = RandomMatrix(l1 + l2, d, 15);
  auto run = [&](int threads, bool bf16) {
    ops::GemmWorkspace ws(threads);
    MatrixRM q = q0, scores(threads * lq, l1 + l2), out(lq, d);
    std::vector<ops::Bf16> qb(lq * d), kb((l1 + l2) * d), vb((l1 + l2) * d),
        pb(threads * lq * ops::SoftmaxPaddedCols(l1 + l2));
    std::vector<float> inv(threads * lq);
    const ops::AttentionBf16Buffers b{qb.data(), kb.data(), vb.data(), pb.data(), inv.data()};
    ops::MultiHeadAttention(q, k.topRows(l1), v.topRows(l1), k.bottomRows(l2), v.bottomRows(l2),
                            heads, scores, out, ws, bf16 ? &b : nullptr);
    return out;
  };
  const MatrixRM fp32 = run(1, false), bf16 = run(1, true), bf16_3 = run(3, true);
  const double err = (bf16 - fp32).cwiseAbs().maxCoeff();
  EXPECT_LT(err, 2e-2);
  EXPECT_GT(err, 0.0) << "bf16 attention equals fp32: bf16 not in use";
  EXPECT_EQ(std::memcmp(bf16.data(), bf16_3.data(), sizeof(float) * bf16.size()), 0);
}

// MultiHeadAttentionBf16 on operands rounded to bf16 already gives the bf16 rounding of what
// the fp32-input bf16 path computes from the fp32 operands (same products, same softmax, each
// output rounded once after its normalisation), with Q|K in one strided buffer as the layer
// keeps them.
TEST(Attention, Bf16OnBf16OperandsIsTheRoundedBf16Path) {
  const int lq = 256, lk = 259, d = 512, heads = 8;
  const MatrixRM q0 = RandomMatrix(lq, d, 16), k = RandomMatrix(lk, d, 17) * 4.0f,
                 v = RandomMatrix(lk, d, 18);
  const int threads = 2;
  ops::GemmWorkspace ws(threads);
  const int64_t ldp = ops::SoftmaxPaddedCols(lk);
  MatrixRM scores(threads * lq, ldp), out(lq, d), work(lq, d);
  std::vector<ops::Bf16> qb(lq * d), kb(lk * d), vb(lk * d), pb(threads * lq * ldp);
  std::vector<float> inv(threads * lq);
  MatrixRM q = q0;
  const ops::AttentionBf16Buffers b{qb.data(), kb.data(), vb.data(), pb.data(), inv.data()};
  ops::MultiHeadAttention(q, k.topRows(lk - 3), v.topRows(lk - 3), k.bottomRows(3), v.bottomRows(3),
                          heads, scores.leftCols(lk), out, ws, &b);
  std::vector<ops::Bf16> ref(lq * d);
  ops::ConvertToBf16(out.data(), lq * d, ref.data());
  // Q in the left half of a (lq, 2D) buffer, as SelfAttention's Q|K projection writes it.
  std::vector<ops::Bf16> q2(lq * 2 * d), kk(lk * d), vv(lk * d), got(lq * d);
  for (int r = 0; r < lq; ++r) ops::ConvertToBf16(q0.row(r).data(), d, q2.data() + r * 2 * d);
  ops::ConvertToBf16(k.data(), lk * d, kk.data());
  ops::ConvertToBf16(v.data(), lk * d, vv.data());
  // Per-slot buffers of their own (the layers' layout), with a wider score row on slot 1.
  std::vector<float> s0(lq * ldp), s1(lq * (ldp + 16)), i0(lq), i1(lq);
  std::vector<ops::Bf16> p0(lq * ldp), p1(lq * ldp);
  const ops::AttentionSlot slots[threads] = {{s0.data(), ldp, p0.data(), i0.data()},
                                             {s1.data(), ldp + 16, p1.data(), i1.data()}};
  ops::MultiHeadAttentionBf16(q2.data(), 2 * d, kk.data(), d, vv.data(), d, lq, lk, d, heads, slots,
                              work, got.data(), ws);
  EXPECT_EQ(got, ref);
}

TEST(LayerNorm, MatchesFormula) {
  const int rows = 5, dim = 64;
  const MatrixRM x = RandomMatrix(rows, dim, 10) * 3.0f;
  const MatrixRM g = RandomMatrix(1, dim, 11), b = RandomMatrix(1, dim, 12);
  MatrixRM y(rows, dim);
  ops::LayerNormRows(x.data(), dim, rows, dim, g.data(), b.data(), y.data(), dim);
  for (int r = 0; r < rows; ++r) {
    const Eigen::RowVectorXd xr = x.row(r).cast<double>();
    const double mean = xr.mean();
    const double var = (xr.array() - mean).square().mean();
    for (int i = 0; i < dim; ++i) {
      const double ref = (xr(i) - mean) / std::sqrt(var + 1e-5) * g(0, i) + b(0, i);
      EXPECT_NEAR(y(r, i), ref, 2e-6 * std::max(1.0, std::abs(ref)));
    }
  }
}

// Every SIMD copy of the LayerNorm and rotary kernels gives the baseline's bits (a row length
// with a tail at every width, strided rows, a large common offset that makes the variance
// sensitive to the summation order).
TEST(LayerNorm, AndRotaryBitIdenticalAtEverySimdLevel) {
  const int rows = 7, dim = 518, stride = 530;
  const MatrixRM x = (RandomMatrix(rows, stride, 31).array() * 3.0f + 40.0f).matrix();
  const MatrixRM g = RandomMatrix(1, dim, 32), b = RandomMatrix(1, dim, 33);
  std::vector<float> freqs(dim / 2);
  for (int i = 0; i < dim / 2; ++i)
    freqs[i] = static_cast<float>(std::pow(10000.0, -2.0 * i / dim));
  const RotaryTable table(freqs.data(), dim, 64);
  MatrixRM base_ln(rows, dim), base_rot(rows, dim);
  ops::LayerNormRowsAtLevel(SimdLevel::kBaseline, x.data(), stride, rows, dim, g.data(), b.data(),
                            base_ln.data(), dim);
  table.ApplyAtLevel(SimdLevel::kBaseline, x.data(), stride, rows, 50, base_rot.data(), dim);
  for (const SimdLevel level : kEveryLevel) {
    if (level > ActiveSimdLevel()) continue;
    MatrixRM ln(rows, dim), rot(rows, dim);
    ops::LayerNormRowsAtLevel(level, x.data(), stride, rows, dim, g.data(), b.data(), ln.data(),
                              dim);
    table.ApplyAtLevel(level, x.data(), stride, rows, 50, rot.data(), dim);
    EXPECT_EQ(std::memcmp(ln.data(), base_ln.data(), sizeof(float) * ln.size()), 0)
        << SimdLevelName(level);
    EXPECT_EQ(std::memcmp(rot.data(), base_rot.data(), sizeof(float) * rot.size()), 0)
        << SimdLevelName(level);
  }
}

TEST(Activations, MatchFormulas) {
  std::vector<float> x = {-30.0f, -5.0f, -1.0f, -0.1f, 0.0f, 0.3f, 2.0f, 9.0f, 30.0f, 100.0f};
  std::vector<float> gelu = x, mish = x, silu = x;
  ops::GeluInPlace(gelu.data(), gelu.size());
  ops::MishInPlace(mish.data(), mish.size());
  ops::SiluInPlace(silu.data(), silu.size());
  for (size_t i = 0; i < x.size(); ++i) {
    const double v = x[i];
    EXPECT_NEAR(gelu[i], 0.5 * v * (1 + std::erf(v / std::sqrt(2.0))), 1e-6 * (1 + std::abs(v)));
    EXPECT_NEAR(mish[i], v * std::tanh(std::log1p(std::exp(v))), 1e-6 * (1 + std::abs(v)));
    EXPECT_NEAR(silu[i], v / (1 + std::exp(-v)), 1e-6 * (1 + std::abs(v)));
    EXPECT_TRUE(std::isfinite(gelu[i]) && std::isfinite(mish[i]) && std::isfinite(silu[i]));
  }
}

TEST(Sinusoidal, SinFirstThenCosWithEitherMath) {
  const int dim = 512, half = 256;
  std::vector<float> e(dim);
  std::vector<ops::TimestepMath> maths = {ops::TimestepMath::kLibm};
  if (ops::DetectTimestepMath() == ops::TimestepMath::kSleefFma)
    maths.push_back(ops::TimestepMath::kSleefFma);
  for (ops::TimestepMath math : maths) {
    const char* name = math == ops::TimestepMath::kLibm ? "libm" : "sleef";
    for (int t : {0, 1, 499, 999}) {
      ops::SinusoidalTimestepEmbedding(t, dim, math, e.data());
      for (int j = 0; j < half; ++j) {
        const double f = std::exp(-j * std::log(10000.0) / (half - 1));
        // |t| * (relative float rounding of f and of the product) bounds the angle error.
        const double tol = 1e-6 + t * f * 4e-7;
        EXPECT_NEAR(e[j], std::sin(t * f), tol) << name << " t " << t << " j " << j;
        EXPECT_NEAR(e[half + j], std::cos(t * f), tol) << name << " t " << t << " j " << j;
      }
    }
  }
}

TEST(Rotary, InterleavedPairsAndPositionOffset) {
  const int dim = 8, rows = 3, first = 5;
  std::vector<float> freqs(dim / 2);
  for (int i = 0; i < dim / 2; ++i)
    freqs[i] = static_cast<float>(std::pow(10000.0, -2.0 * i / dim));
  const RotaryTable table(freqs.data(), dim, 16);
  const MatrixRM x = RandomMatrix(rows, dim, 13);
  MatrixRM y(rows, dim);
  table.Apply(x.data(), dim, rows, first, y.data(), dim);
  for (int r = 0; r < rows; ++r) {
    for (int i = 0; i < dim / 2; ++i) {
      const double th = static_cast<double>(first + r) * freqs[i];
      EXPECT_NEAR(y(r, 2 * i), x(r, 2 * i) * std::cos(th) - x(r, 2 * i + 1) * std::sin(th), 1e-6);
      EXPECT_NEAR(y(r, 2 * i + 1), x(r, 2 * i + 1) * std::cos(th) + x(r, 2 * i) * std::sin(th),
                  1e-6);
    }
  }
}

// Threads never change a product: tiles have fixed column boundaries and each is one
// single-threaded library call (ops/gemm.h), so 1..5 threads give the same bits.
TEST(Gemm, ThreadCountInvariance) {
  for (const Shape s : {Shape{256, 1536, 512}, Shape{256, 139, 512}, Shape{104, 1026, 64},
                        Shape{3, 512, 512}, Shape{256, 512, 1024}}) {
    const MatrixRM a = RandomMatrix(s.m, s.k, 11), b = RandomMatrix(s.n, s.k, 12);
    const MatrixRM bias = RandomMatrix(1, s.n, 13);
    const ops::DenseWeight w{b.data(), nullptr, s.n, s.k};
    std::vector<MatrixRM> plain, dense;
    for (int threads : {1, 2, 3, 5}) {
      ops::GemmWorkspace ws(threads);
      ASSERT_EQ(ws.threads(), threads);
      MatrixRM c(s.m, s.n), y(s.m, s.n);
      ops::GemmABt(a.data(), s.k, b.data(), s.k, c.data(), s.n, s.m, s.n, s.k, false, ws);
      ops::Dense(a.data(), s.k, w, bias.data(), true, ops::Precision::kFp32, y.data(), s.n, s.m,
                 ws);
      plain.push_back(c);
      dense.push_back(y);
    }
    for (size_t i = 1; i < plain.size(); ++i) {
      EXPECT_TRUE((plain[i].array() == plain[0].array()).all()) << s.m << "x" << s.n << " #" << i;
      EXPECT_TRUE((dense[i].array() == dense[0].array()).all()) << s.m << "x" << s.n << " #" << i;
    }
  }
}

// The fused epilogue is bias then GELU(erf), as Linear + GeluInPlace, on every backend.
TEST(Gemm, DenseWithBiasAndGeluOnEveryBackend) {
  const int m = 256, n = 300, k = 512;
  const MatrixRM x = RandomMatrix(m, k, 21), wt = RandomMatrix(n, k, 22),
                 bias = RandomMatrix(1, n, 23);
  MatrixRMd ref = x.cast<double>() * wt.cast<double>().transpose();
  ref.rowwise() += bias.cast<double>().row(0);
  for (Eigen::Index i = 0; i < ref.size(); ++i) {
    const double v = ref.data()[i];
    ref.data()[i] = 0.5 * v * (1.0 + std::erf(v / std::sqrt(2.0)));
  }
  const ops::DenseWeight w{wt.data(), nullptr, n, k};
  for (const ops::GemmBackend backend : {ops::GemmBackend::kOneDnn, ops::GemmBackend::kEigen}) {
    ops::GemmWorkspace ws(2, backend);
    MatrixRM y(m, n);
    ops::Dense(x.data(), k, w, bias.data(), true, ops::Precision::kFp32, y.data(), n, m, ws);
    EXPECT_LT(MaxRelDiff(y, ref.cast<float>()), 1e-5) << ops::GemmBackendName(backend);
  }
}

TEST(Gemm, Bf16RoundsToNearestEven) {
  const float in[] = {1.0f, 1.0f + 0x1p-8f, 1.0f + 3 * 0x1p-8f, -2.5f, INFINITY, NAN, 0x1p-130f};
  ops::Bf16 out[7];
  ops::ConvertToBf16(in, 7, out);
  EXPECT_EQ(out[0], 0x3f80);  // exact
  EXPECT_EQ(out[1], 0x3f80);  // halfway: to even
  EXPECT_EQ(out[2], 0x3f82);  // halfway: to even (up)
  EXPECT_EQ(out[3], 0xc020);
  EXPECT_EQ(out[4], 0x7f80);
  EXPECT_EQ(out[5] & 0x7fc0, 0x7fc0);  // still a (quiet) NaN
  EXPECT_EQ(out[6], 0x0008);           // subnormal: 2^-130 = 8 units of 2^-133
}

// bf16 inputs (8 significant bits), fp32 accumulation: the product of unit-range operands
// over k = 512 stays within 1 % of the fp32 product's range; the same thread invariance holds.
TEST(Gemm, Bf16DenseIsCloseToFp32AndThreadInvariant) {
  const int m = 256, n = 512, k = 512;
  const MatrixRM x = RandomMatrix(m, k, 31), wt = RandomMatrix(n, k, 32),
                 bias = RandomMatrix(1, n, 33);
  std::vector<ops::Bf16> wb(static_cast<size_t>(n) * k);
  ops::ConvertToBf16(wt.data(), n * k, wb.data());
  const ops::DenseWeight w{wt.data(), wb.data(), n, k};
  MatrixRM ref(m, n), y1(m, n), y3(m, n);
  ops::GemmWorkspace ws1(1), ws3(3);
  ops::Dense(x.data(), k, w, bias.data(), false, ops::Precision::kFp32, ref.data(), n, m, ws1);
  ops::Dense(x.data(), k, w, bias.data(), false, ops::Precision::kBf16, y1.data(), n, m, ws1);
  ops::Dense(x.data(), k, w, bias.data(), false, ops::Precision::kBf16, y3.data(), n, m, ws3);
  const double rel = MaxRelDiff(y1, ref);
  EXPECT_LT(rel, 1e-2);
  EXPECT_GT(rel, 0.0);  // it really ran in bf16
  EXPECT_TRUE((y1.array() == y3.array()).all());
}

// bf16 Dense on weights packed for the inner-product kernel (ops/gemm.h PackedBf16Weight): the
// product of the same bf16 operands as the matmul path (fp32 accumulation in another order:
// within a few ulp of the sums' magnitude), bias and GELU fused, bit-identical for 1 and 3
// threads, and a Rows-style view (from tile 1) gives the bits of the whole product's columns.
TEST(Gemm, PackedBf16DenseMatchesMatmulAndIsThreadInvariant) {
  const int m = 104, n = 150 + 256, k = 139;  // a 22-column last tile, an odd k
  const MatrixRM x = RandomMatrix(m, k, 61), wt = RandomMatrix(n, k, 62),
                 bias = RandomMatrix(1, n, 63);
  std::vector<ops::Bf16> wb(static_cast<size_t>(n) * k);
  ops::ConvertToBf16(wt.data(), n * k, wb.data());
  const ops::PackedBf16Weight packed = ops::PackedBf16Weight::Pack(wb.data(), n, k);
  if (packed.empty()) GTEST_SKIP() << "no brgemm inner product for bf16 on this CPU";
  EXPECT_EQ(packed.out(), n);
  EXPECT_GE(packed.bytes(), sizeof(ops::Bf16) * n * k);
  const ops::DenseWeight plain{wt.data(), wb.data(), n, k};
  const ops::DenseWeight fast{wt.data(), wb.data(), n, k, &packed, 0};
  ops::GemmWorkspace ws1(1), ws3(3);
  MatrixRM ref(m, n), y1(m, n), y3(m, n);
  ops::Dense(x.data(), k, plain, bias.data(), true, ops::Precision::kBf16, ref.data(), n, m, ws1);
  ops::Dense(x.data(), k, fast, bias.data(), true, ops::Precision::kBf16, y1.data(), n, m, ws1);
  ops::Dense(x.data(), k, fast, bias.data(), true, ops::Precision::kBf16, y3.data(), n, m, ws3);
  EXPECT_LT((y1 - ref).cwiseAbs().maxCoeff(), 1e-4f * (1.0f + ref.cwiseAbs().maxCoeff()));
  EXPECT_EQ(std::memcmp(y1.data(), y3.data(), sizeof(float) * y1.size()), 0);
  // Output rows 128.. of the weight as their own Dense (packed tile 1 on).
  const int first = 128, count = n - first;
  const ops::DenseWeight view{wt.data() + first * k, wb.data() + first * k, count, k, &packed, 1};
  MatrixRM yv(m, count);
  ops::Dense(x.data(), k, view, bias.data() + first, true, ops::Precision::kBf16, yv.data(), count,
             m, ws1);
  EXPECT_EQ(yv, y1.rightCols(count));
}

// A bf16 Dense whose output is whole packed tiles and dense runs whole-width, in blocks of 64
// rows (ops/gemm.cc PackedRows), where oneDNN's layout of the whole weight is its packed
// tiles end to end (brgemm on avx512_core_bf16: blocks of 64 output rows). The same product as
// the column tiles that a strided y takes, thread invariant, and a view of whole tiles too.
TEST(Gemm, PackedBf16DenseRunsWholeWidthInRowBlocks) {
  const int n = 6 * 128, k = 139;  // six whole tiles, an odd k
  const MatrixRM wt = RandomMatrix(n, k, 71), bias = RandomMatrix(1, n, 73);
  std::vector<ops::Bf16> wb(static_cast<size_t>(n) * k);
  ops::ConvertToBf16(wt.data(), n * k, wb.data());
  const ops::PackedBf16Weight packed = ops::PackedBf16Weight::Pack(wb.data(), n, k);
  if (packed.empty()) GTEST_SKIP() << "no brgemm inner product for bf16 on this CPU";
  const std::string isa = ops::DescribeGemm(ops::Precision::kBf16).isa;
  const ops::DenseWeight w{wt.data(), wb.data(), n, k, &packed, 0};
  for (const int m : {256, 104, 3}) {
    const MatrixRM x = RandomMatrix(m, k, 72 + m);
    ops::GemmWorkspace ws1(1), ws3(3);
    MatrixRM tiled(m, n + 16), y1(m, n), y3(m, n);
    ops::Dense(x.data(), k, w, bias.data(), true, ops::Precision::kBf16, tiled.data(), n + 16, m,
               ws1);
    const int64_t calls = ws1.library_calls();
    ops::Dense(x.data(), k, w, bias.data(), true, ops::Precision::kBf16, y1.data(), n, m, ws1);
    ops::Dense(x.data(), k, w, bias.data(), true, ops::Precision::kBf16, y3.data(), n, m, ws3);
    const int64_t blocks = (m + 63) / 64;
    if (isa == "avx512_core_bf16") {
      EXPECT_EQ(calls, 6) << "column tiles, m " << m;
      EXPECT_EQ(ws1.library_calls() - calls, blocks) << "row blocks, m " << m;
    }
    const MatrixRM ref = tiled.leftCols(n);
    EXPECT_LT((y1 - ref).cwiseAbs().maxCoeff(), 1e-4f * (1.0f + ref.cwiseAbs().maxCoeff()))
        << "m " << m;
    EXPECT_EQ(std::memcmp(y1.data(), y3.data(), sizeof(float) * y1.size()), 0) << "m " << m;
    // Output rows 256.. (packed tiles 2..5) as their own Dense, as Linear::Rows makes it.
    const int first = 256, count = n - first;
    const ops::DenseWeight view{wt.data() + first * k, wb.data() + first * k, count, k, &packed, 2};
    MatrixRM yv(m, count);
    ops::Dense(x.data(), k, view, bias.data() + first, true, ops::Precision::kBf16, yv.data(),
               count, m, ws3);
    EXPECT_LT((yv - y1.rightCols(count)).cwiseAbs().maxCoeff(),
              1e-4f * (1.0f + ref.cwiseAbs().maxCoeff()))
        << "m " << m;
  }
}

// DenseBf16 (ops/gemm.h) on bf16 activations: a bf16 output is the fp32 output rounded
// (ConvertToBf16), a bf16 input already rounded gives the product of the fp32 input, on the
// packed whole-width path and on the column tiles of plain bf16 weights, bit for bit.
TEST(Gemm, DenseBf16TakesAndGivesBf16Activations) {
  const int m = 104, n = 4 * 128, k = 139;
  const MatrixRM x = RandomMatrix(m, k, 81), wt = RandomMatrix(n, k, 82),
                 bias = RandomMatrix(1, n, 83);
  std::vector<ops::Bf16> wb(static_cast<size_t>(n) * k), xb(static_cast<size_t>(m) * k);
  ops::ConvertToBf16(wt.data(), n * k, wb.data());
  ops::ConvertToBf16(x.data(), m * k, xb.data());
  const ops::PackedBf16Weight packed = ops::PackedBf16Weight::Pack(wb.data(), n, k);
  ops::GemmWorkspace ws(2);
  for (const bool use_packed : {false, true}) {
    if (use_packed && packed.empty()) continue;
    const ops::DenseWeight w{wt.data(), wb.data(), n, k, use_packed ? &packed : nullptr, 0};
    MatrixRM y(m, n), y_from_b(m, n);
    ops::Dense(x.data(), k, w, bias.data(), true, ops::Precision::kBf16, y.data(), n, m, ws);
    ops::DenseBf16(nullptr, 0, xb.data(), w, bias.data(), true, y_from_b.data(), n, nullptr, m, ws);
    EXPECT_EQ(y_from_b, y) << "packed " << use_packed;
    std::vector<ops::Bf16> yb(static_cast<size_t>(m) * n), ref(yb.size());
    ops::ConvertToBf16(y.data(), m * n, ref.data());
    ops::DenseBf16(x.data(), k, nullptr, w, bias.data(), true, nullptr, 0, yb.data(), m, ws);
    EXPECT_EQ(yb, ref) << "packed " << use_packed;
  }
}

// DenseBf16Rows (ops/gemm.h): two products and a prologue that makes their inputs row by row
// (here: x2 = 2 x + 1, x3 = -x) give the bits of the prologue over all rows, then each
// DenseBf16; the prologue sees every row once, in blocks of whole rows; on the packed path and
// on column tiles.
TEST(Gemm, DenseBf16RowsRunsThePrologueAndEveryProduct) {
  const int m = 200, n = 3 * 128, k = 96;
  const MatrixRM x = RandomMatrix(m, k, 91), wt = RandomMatrix(n, k, 92),
                 bias = RandomMatrix(1, n, 93);
  std::vector<ops::Bf16> wb(static_cast<size_t>(n) * k);
  ops::ConvertToBf16(wt.data(), n * k, wb.data());
  const ops::PackedBf16Weight packed = ops::PackedBf16Weight::Pack(wb.data(), n, k);
  for (const bool use_packed : {false, true}) {
    if (use_packed && packed.empty()) continue;
    const ops::DenseWeight w{wt.data(), wb.data(), n, k, use_packed ? &packed : nullptr, 0};
    ops::GemmWorkspace ws(3);
    MatrixRM x2(m, k), x3(m, k), ref2 = MatrixRM(m, k), ref3 = MatrixRM(m, k);
    ref2 = (x * 2.0f).array() + 1.0f;
    ref3 = -x;
    std::vector<std::atomic<int>> seen(m);
    auto prologue = [&](int64_t r0, int64_t r1) {
      for (int64_t r = r0; r < r1; ++r) {
        x2.row(r) = (x.row(r) * 2.0f).array() + 1.0f;
        x3.row(r) = -x.row(r);
        seen[r].fetch_add(1);
      }
    };
    MatrixRM y(m, n), want_y(m, n);
    std::vector<ops::Bf16> yb(static_cast<size_t>(m) * n), want_yb(yb.size());
    const ops::DenseJob jobs[] = {
        {x2.data(), k, nullptr, w, bias.data(), false, y.data(), n, nullptr},
        {x3.data(), k, nullptr, w, nullptr, true, nullptr, 0, yb.data()}};
    ops::DenseBf16Rows(jobs, 2, m, ops::MakeRowPrologue(prologue), ws);
    for (int r = 0; r < m; ++r) EXPECT_EQ(seen[r].load(), 1) << "row " << r;
    EXPECT_EQ(x2, ref2);
    ops::DenseBf16(ref2.data(), k, nullptr, w, bias.data(), false, want_y.data(), n, nullptr, m,
                   ws);
    ops::DenseBf16(ref3.data(), k, nullptr, w, nullptr, true, nullptr, 0, want_yb.data(), m, ws);
    EXPECT_EQ(y, want_y) << "packed " << use_packed;
    EXPECT_EQ(yb, want_yb) << "packed " << use_packed;
  }
}

TEST(Gemm, FingerprintNamesLibraryIsaAndPrecision) {
  const ops::GemmInfo info = ops::DescribeGemm(ops::Precision::kBf16);
  EXPECT_EQ(info.backend, "onednn");
  EXPECT_FALSE(info.version.empty());
  EXPECT_FALSE(info.isa.empty());
  EXPECT_EQ(info.precision, "bf16");
  EXPECT_EQ(ops::GemmFingerprint(ops::Precision::kFp32),
            "onednn-" + info.version + "/" + info.isa + "/fp32");
  EXPECT_FALSE(ops::ParsePrecision("fp16").ok());
  EXPECT_EQ(*ops::ParsePrecision("bf16"), ops::Precision::kBf16);
}

// bf16 where oneDNN has it (AVX-512 and up), else a clear error at load instead of a library
// exception in the first GEMM (run with ONEDNN_MAX_CPU_ISA=AVX2 to see the error branch).
TEST(Gemm, PrecisionSupportIsCheckedWithAClearError) {
  EXPECT_TRUE(ops::CheckPrecisionSupported(ops::Precision::kFp32).ok());
  EXPECT_TRUE(ops::CheckPrecisionSupported(ops::Precision::kFp32, ops::GemmBackend::kEigen).ok());
  const Status eigen =
      ops::CheckPrecisionSupported(ops::Precision::kBf16, ops::GemmBackend::kEigen);
  EXPECT_FALSE(eigen.ok());
  EXPECT_NE(eigen.ToString().find("precision bf16 is not available with eigen"), std::string::npos)
      << eigen.ToString();
  const std::string isa = ops::DescribeGemm(ops::Precision::kBf16).isa;
  const Status onednn = ops::CheckPrecisionSupported(ops::Precision::kBf16);
  EXPECT_EQ(onednn.ok(), isa.rfind("avx512", 0) == 0) << isa << ": " << onednn.ToString();
  if (!onednn.ok()) {
    EXPECT_NE(onednn.ToString().find("kernel ISA " + isa), std::string::npos) << onednn.ToString();
  }
}

}  // namespace
}  // namespace lodge::nn
