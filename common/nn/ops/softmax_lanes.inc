// The lane kernel of softmax.cc, compiled once per SIMD level (common/base/simd.h): included by
// softmax.cc inside a namespace per level that defines Vf / Vi (kWidth floats / int32, the
// level's native vector), kWidth, and LODGE_SIMD_SSE41 / LODGE_SIMD_AVX2 / LODGE_SIMD_AVX512 /
// LODGE_SIMD_AVX512_BF16 (0 or 1) for the few steps done by an instruction of that level (all
// 0 under clang, where the level copies compile at the baseline ISA; undefined again at the end
// of this file); the constants come from softmax.cc. A row is processed in blocks of kLanes = 16
// floats, kLanes / kWidth vectors each, so that element i always lands in sum lane i % 16 whatever
// the vector width.
//
// The level-specific instructions compute the same IEEE results as the generic operations they
// replace (so every level keeps the same bits):
// - round to nearest even (roundps / vrndscaleps) of t = x log2(e) in [-126, 0] equals
//   (t + 1.5 * 2^23) - 1.5 * 2^23 except that it keeps t's sign on a zero; exp's reduction
//   x - n ln2 is the same for n = +0 and -0, and 2^(+-0) = 1;
// - vscalefps(y, n) = y * 2^n rounded once, as the product with 2^n built from exponent bits;
// - vcvtneps2bf16 rounds to nearest even and quiets NaN like RoundBf16, but reads a subnormal
//   input as zero, so a vector holding one (|x| < 2^-126, rare) takes the integer path.
// NOLINT(build/header_guard): included several times on purpose.

constexpr int kVectors = kLanes / kWidth;
struct Block {
  Vf v[kVectors];
};

inline __attribute__((always_inline)) Vf Splat(float s) { return Vf{} + s; }

inline __attribute__((always_inline)) Vf Load(const float* p) {
  Vf v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

inline __attribute__((always_inline)) void Store(float* p, Vf v) { std::memcpy(p, &v, sizeof v); }

// bf16 rounding of every lane, bit for bit the scalar RoundBf16 of softmax.cc (nearest even,
// NaN kept quiet); integer operations only.
typedef uint32_t Vu __attribute__((vector_size(sizeof(Vf))));
typedef uint16_t Vh __attribute__((vector_size(sizeof(Vf) / 2)));
inline __attribute__((always_inline)) void StoreBf16Integer(Bf16* p, Vf x) {
  Vu u;
  std::memcpy(&u, &x, sizeof u);
  const Vi nan = (Vi)(u & 0x7fffffffu) > 0x7f800000;
  const Vu rounded = (u + 0x7fffu + ((u >> 16) & 1u)) >> 16;
  const Vu quiet = (u >> 16) | 0x40u;
  const Vh h = __builtin_convertvector(nan ? quiet : rounded, Vh);
  std::memcpy(p, &h, sizeof h);
}

// StoreBf16 for lanes that are zero or normal floats (no subnormal to route around).
inline __attribute__((always_inline)) void StoreBf16NormalOrZero(Bf16* p, Vf x) {
#if LODGE_SIMD_AVX512_BF16
  const __m256bh h = _mm512_cvtneps_pbh((__m512)x);
  std::memcpy(p, &h, sizeof h);
#else
  StoreBf16Integer(p, x);
#endif
}

inline __attribute__((always_inline)) void StoreBf16(Bf16* p, Vf x) {
#if LODGE_SIMD_AVX512_BF16
  const __m512i u = (__m512i)x;
  const __m512i magnitude = _mm512_and_si512(u, _mm512_set1_epi32(0x7fffffff));
  // magnitude - 1 < 0x7fffff exactly for the subnormals (0 wraps around to the top)
  const __mmask16 subnormal = _mm512_cmplt_epu32_mask(
      _mm512_sub_epi32(magnitude, _mm512_set1_epi32(1)), _mm512_set1_epi32(0x007fffff));
  if (__builtin_expect(subnormal == 0, 1)) {
    const __m256bh h = _mm512_cvtneps_pbh((__m512)x);
    std::memcpy(p, &h, sizeof h);
    return;
  }
#endif
  StoreBf16Integer(p, x);
}

void ConvertToBf16(const float* x, int64_t n, Bf16* out) {
  int64_t i = 0;
  for (; i + kWidth <= n; i += kWidth) StoreBf16(out + i, Load(x + i));
  for (; i < n; ++i) out[i] = RoundBf16(x[i]);
}

// Row r of x (stride ldx) times scale[r] into row r of out (stride ldo).
void ConvertScaledRowsToBf16(const float* x, int64_t ldx, int64_t rows, int64_t n,
                             const float* scale, Bf16* out, int64_t ldo) {
  for (int64_t r = 0; r < rows; ++r, x += ldx, out += ldo) {
    const float sr = scale[r];
    int64_t i = 0;
    for (; i + kWidth <= n; i += kWidth) StoreBf16(out + i, Load(x + i) * sr);
    for (; i < n; ++i) out[i] = RoundBf16(x[i] * sr);
  }
}

// Every lane rounded to the nearest integer, ties to even (|t| < 2^22).
inline __attribute__((always_inline)) Vf RoundToEven(Vf t) {
  constexpr int kMode = _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC;
#if LODGE_SIMD_AVX512
  return (Vf)_mm512_roundscale_ps((__m512)t, kMode);
#elif LODGE_SIMD_AVX2
  return (Vf)_mm256_round_ps((__m256)t, kMode);
#elif LODGE_SIMD_SSE41
  return (Vf)_mm_round_ps((__m128)t, kMode);  // SSE4.1, part of x86-64-v2
#else
  (void)kMode;
  return (t + kRoundMagic) - kRoundMagic;  // the same integer (1.5 * 2^23 rounds to one)
#endif
}

// exp of every lane (softmax.h: Cephes expf; lanes below kExpLo give 0).
inline __attribute__((always_inline)) Vf Exp(Vf x) {
  const Vf lo = Splat(kExpLo);
  const Vi underflow = x < lo;
  x = underflow ? lo : x;
  const Vf n = RoundToEven(x * kLog2e);  // round(x / ln2), in [-126, 0]
  Vf r = x - n * kLn2Hi;                 // exact: kLn2Hi has 9 bits
  r = r - n * kLn2Lo;
  const Vf r2 = r * r;
  Vf p = r * kExpCoeffs[0] + kExpCoeffs[1];
  for (int c = 2; c < 6; ++c) p = p * r + kExpCoeffs[c];
  const Vf y = p * r2 + r + 1.0f;
#if LODGE_SIMD_AVX512
  const Vf e = (Vf)_mm512_scalef_ps((__m512)y, (__m512)n);
#else
  const Vi bits = (__builtin_convertvector(n, Vi) + 127) << 23;  // 2^n from the exponent bits
  Vf scale;
  std::memcpy(&scale, &bits, sizeof scale);
  const Vf e = y * scale;
#endif
  return underflow ? Splat(0.0f) : e;
}

// exp of every lane for the bf16 path (softmax.h: ExpRowsToBf16): 2^t, t = x log2(e), as
// 2^n * P(t - n), n = round(t), P the degree-4 interpolant of 2^f on [-1/2, 1/2]; lanes below
// kExpLo give 0, and the results above stay normal floats.
inline __attribute__((always_inline)) Vf ExpForBf16(Vf x) {
  const Vi underflow = x < Splat(kExpLo);
  Vf t = x * kLog2e;
  t = underflow ? Splat(kExpLo * kLog2e) : t;
  const Vf n = RoundToEven(t);
  const Vf f = t - n;
  Vf p = f * kExp2Coeffs[4] + kExp2Coeffs[3];
  for (int c = 2; c >= 0; --c) p = p * f + kExp2Coeffs[c];
#if LODGE_SIMD_AVX512
  const Vf e = (Vf)_mm512_scalef_ps((__m512)p, (__m512)n);
#else
  const Vi bits = (__builtin_convertvector(n, Vi) + 127) << 23;  // 2^n from the exponent bits
  Vf scale;
  std::memcpy(&scale, &bits, sizeof scale);
  const Vf e = p * scale;
#endif
  return underflow ? Splat(0.0f) : e;
}

// Lane l of the result is lane (l + By) % kWidth of v.
template <int By, int... L>
inline __attribute__((always_inline)) Vf RotateLanes(Vf v, std::integer_sequence<int, L...>) {
  return __builtin_shufflevector(v, v, ((L + By) & (kWidth - 1))...);
}
template <int By>
inline __attribute__((always_inline)) Vf RotateLanes(Vf v) {
  return RotateLanes<By>(v, std::make_integer_sequence<int, kWidth>{});
}

// The kWidth lanes of v combined as a tree: lane l with lane l + kWidth / 2, then with
// l + kWidth / 4, ..., down to lane 0. Sum: a + b in that order; max: exact, so any order.
inline __attribute__((always_inline)) float SumOfLanes(Vf v) {
  if constexpr (kWidth >= 16) v = v + RotateLanes<8>(v);
  if constexpr (kWidth >= 8) v = v + RotateLanes<4>(v);
  v = v + RotateLanes<2>(v);
  v = v + RotateLanes<1>(v);
  return v[0];
}
inline __attribute__((always_inline)) Vf MaxOf(Vf a, Vf b) { return b > a ? b : a; }
inline __attribute__((always_inline)) float MaxOfLanes(Vf v) {
  if constexpr (kWidth >= 16) v = MaxOf(v, RotateLanes<8>(v));
  if constexpr (kWidth >= 8) v = MaxOf(v, RotateLanes<4>(v));
  v = MaxOf(v, RotateLanes<2>(v));
  v = MaxOf(v, RotateLanes<1>(v));
  return v[0];
}

// One row of n floats: the probabilities in place. padded: x has room for RoundUp(n, kLanes)
// columns; the extra ones are filled with -inf (so they end as 0) and the row runs as whole
// blocks.
void SoftmaxRow(float* x, int64_t n, bool padded) {
  if (padded) {
    const int64_t whole = (n + kLanes - 1) / kLanes * kLanes;
    for (int64_t i = n; i < whole; ++i) x[i] = -INFINITY;
    n = whole;
  }
  const int64_t body = n / kLanes * kLanes;
  Vf vmax = Splat(-INFINITY);
  for (int64_t i = 0; i < body; i += kWidth) {
    const Vf v = Load(x + i);
    vmax = v > vmax ? v : vmax;
  }
  float mx = MaxOfLanes(vmax);
  for (int64_t i = body; i < n; ++i) mx = x[i] > mx ? x[i] : mx;

  Block acc;
  for (Vf& a : acc.v) a = Splat(0.0f);
#pragma GCC unroll 4  // independent blocks in flight (the sum order is unchanged): +4 %
  for (int64_t i = 0; i < body; i += kLanes) {
    for (int j = 0; j < kVectors; ++j) {
      const Vf e = Exp(Load(x + i + j * kWidth) - mx);
      Store(x + i + j * kWidth, e);
      acc.v[j] += e;
    }
  }
  if (body < n) {  // the tail through the same lanes, padded with -inf (exp = 0)
    float tail[kLanes];
    for (int l = 0; l < kLanes; ++l) tail[l] = body + l < n ? x[body + l] : -INFINITY;
    for (int j = 0; j < kVectors; ++j) {
      const Vf e = Exp(Load(tail + j * kWidth) - mx);
      Store(tail + j * kWidth, e);
      acc.v[j] += e;
    }
    for (int64_t i = body; i < n; ++i) x[i] = tail[i - body];
  }
  // The 16 lane sums in a fixed tree: lane l + lane l + 8, then + 4, then + 2, then + 1 (the
  // vectors first while a step spans whole vectors, then within the last one).
  for (int half = kVectors / 2; half >= 1; half /= 2) {
    for (int j = 0; j < half; ++j) acc.v[j] = acc.v[j] + acc.v[j + half];
  }
  const float inv = 1.0f / SumOfLanes(acc.v[0]);
  for (int64_t i = 0; i < body; i += kWidth) Store(x + i, Load(x + i) * inv);
  for (int64_t i = body; i < n; ++i) x[i] *= inv;
}

void SoftmaxRows(float* x, int64_t ld, int64_t rows, int64_t cols, bool padded) {
  for (int64_t r = 0; r < rows; ++r) SoftmaxRow(x + r * ld, cols, padded);
}

// One row of n floats: out = bf16(exp((x - max) * scale)), returns 1 / (sum of the fp32
// exponentials, in SoftmaxRow's lane tree). x is read only, except its pad columns when
// `padded` (-inf, as in SoftmaxRow; out's pad columns end as 0).
float ExpRowToBf16(float* x, int64_t n, float scale, Bf16* out, bool padded) {
  if (padded) {
    const int64_t whole = (n + kLanes - 1) / kLanes * kLanes;
    for (int64_t i = n; i < whole; ++i) x[i] = -INFINITY;
    n = whole;
  }
  const int64_t body = n / kLanes * kLanes;
  Vf vmax = Splat(-INFINITY);
  for (int64_t i = 0; i < body; i += kWidth) {
    const Vf v = Load(x + i);
    vmax = v > vmax ? v : vmax;
  }
  float mx = MaxOfLanes(vmax);
  for (int64_t i = body; i < n; ++i) mx = x[i] > mx ? x[i] : mx;

  Block acc;
  for (Vf& a : acc.v) a = Splat(0.0f);
#pragma GCC unroll 4
  for (int64_t i = 0; i < body; i += kLanes) {
    for (int j = 0; j < kVectors; ++j) {
      const Vf e = ExpForBf16((Load(x + i + j * kWidth) - mx) * scale);
      StoreBf16NormalOrZero(out + i + j * kWidth, e);  // ExpForBf16: 0 or normal
      acc.v[j] += e;
    }
  }
  if (body < n) {  // the tail through the same lanes, padded with -inf (exp = 0)
    float tail[kLanes];
    for (int l = 0; l < kLanes; ++l) tail[l] = body + l < n ? x[body + l] : -INFINITY;
    for (int j = 0; j < kVectors; ++j) {
      const Vf e = ExpForBf16((Load(tail + j * kWidth) - mx) * scale);
      Store(tail + j * kWidth, e);
      acc.v[j] += e;
    }
    for (int64_t i = body; i < n; ++i) out[i] = RoundBf16(tail[i - body]);
  }
  for (int half = kVectors / 2; half >= 1; half /= 2) {
    for (int j = 0; j < half; ++j) acc.v[j] = acc.v[j] + acc.v[j + half];
  }
  return 1.0f / SumOfLanes(acc.v[0]);
}

// ExpRowToBf16 on two rows of whole blocks (n a multiple of kLanes) at once, the same
// operations per row in the same order (so the same bits): the two rows' reductions (max, sum,
// reciprocal) are latency chains that now overlap.
void ExpRowPairToBf16(const float* x0, const float* x1, int64_t n, float scale, Bf16* out0,
                      Bf16* out1, float* inv0, float* inv1) {
  Vf vmax0 = Splat(-INFINITY), vmax1 = Splat(-INFINITY);
  for (int64_t i = 0; i < n; i += kWidth) {
    const Vf v0 = Load(x0 + i), v1 = Load(x1 + i);
    vmax0 = v0 > vmax0 ? v0 : vmax0;
    vmax1 = v1 > vmax1 ? v1 : vmax1;
  }
  const float mx0 = MaxOfLanes(vmax0), mx1 = MaxOfLanes(vmax1);
  Block acc0, acc1;
  for (Vf& a : acc0.v) a = Splat(0.0f);
  for (Vf& a : acc1.v) a = Splat(0.0f);
#pragma GCC unroll 2
  for (int64_t i = 0; i < n; i += kLanes) {
    for (int j = 0; j < kVectors; ++j) {
      const Vf e0 = ExpForBf16((Load(x0 + i + j * kWidth) - mx0) * scale);
      const Vf e1 = ExpForBf16((Load(x1 + i + j * kWidth) - mx1) * scale);
      StoreBf16NormalOrZero(out0 + i + j * kWidth, e0);  // ExpForBf16: 0 or normal
      StoreBf16NormalOrZero(out1 + i + j * kWidth, e1);
      acc0.v[j] += e0;
      acc1.v[j] += e1;
    }
  }
  for (int half = kVectors / 2; half >= 1; half /= 2) {
    for (int j = 0; j < half; ++j) {
      acc0.v[j] = acc0.v[j] + acc0.v[j + half];
      acc1.v[j] = acc1.v[j] + acc1.v[j + half];
    }
  }
  *inv0 = 1.0f / SumOfLanes(acc0.v[0]);
  *inv1 = 1.0f / SumOfLanes(acc1.v[0]);
}

void ExpRowsToBf16(float* x, int64_t ld, int64_t rows, int64_t cols, float scale, Bf16* out,
                   int64_t ldo, float* inv_sum, bool padded) {
  int64_t r = 0;
  if (padded) {  // rows of whole blocks: two at a time
    const int64_t whole = (cols + kLanes - 1) / kLanes * kLanes;
    for (; r + 2 <= rows; r += 2) {
      float* x0 = x + r * ld;
      float* x1 = x0 + ld;
      for (int64_t i = cols; i < whole; ++i) x0[i] = x1[i] = -INFINITY;
      ExpRowPairToBf16(x0, x1, whole, scale, out + r * ldo, out + (r + 1) * ldo, &inv_sum[r],
                       &inv_sum[r + 1]);
    }
  }
  for (; r < rows; ++r) inv_sum[r] = ExpRowToBf16(x + r * ld, cols, scale, out + r * ldo, padded);
}

#undef LODGE_SIMD_AVX512_BF16
#undef LODGE_SIMD_AVX512
#undef LODGE_SIMD_AVX2
#undef LODGE_SIMD_SSE41
