// The lane kernel of softmax.cc, compiled once per SIMD level (common/base/simd.h): included by
// softmax.cc inside a namespace per level that defines Vf / Vi (kWidth floats / int32, the
// level's native vector) and kWidth; the constants come from softmax.cc. A row is processed in
// blocks of kLanes = 16 floats, kLanes / kWidth vectors each, so that element i always lands in
// sum lane i % 16 whatever the vector width.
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
inline __attribute__((always_inline)) void StoreBf16(Bf16* p, Vf x) {
  Vu u;
  std::memcpy(&u, &x, sizeof u);
  const Vi nan = (Vi)(u & 0x7fffffffu) > 0x7f800000;
  const Vu rounded = (u + 0x7fffu + ((u >> 16) & 1u)) >> 16;
  const Vu quiet = (u >> 16) | 0x40u;
  const Vh h = __builtin_convertvector(nan ? quiet : rounded, Vh);
  std::memcpy(p, &h, sizeof h);
}

void ConvertToBf16(const float* x, int64_t n, Bf16* out) {
  int64_t i = 0;
  for (; i + kWidth <= n; i += kWidth) StoreBf16(out + i, Load(x + i));
  for (; i < n; ++i) out[i] = RoundBf16(x[i]);
}

// exp of every lane (softmax.h: Cephes expf; lanes below kExpLo give 0).
inline __attribute__((always_inline)) Vf Exp(Vf x) {
  const Vf lo = Splat(kExpLo);
  const Vi underflow = x < lo;
  x = underflow ? lo : x;
  const Vf n = (x * kLog2e + kRoundMagic) - kRoundMagic;  // round(x / ln2), ties to even
  Vf r = x - n * kLn2Hi;                                  // exact: kLn2Hi has 9 bits
  r = r - n * kLn2Lo;
  const Vf r2 = r * r;
  Vf p = r * kExpCoeffs[0] + kExpCoeffs[1];
  for (int c = 2; c < 6; ++c) p = p * r + kExpCoeffs[c];
  const Vf y = p * r2 + r + 1.0f;
  const Vi bits = (__builtin_convertvector(n, Vi) + 127) << 23;  // 2^n, n in [-126, 0]
  Vf scale;
  std::memcpy(&scale, &bits, sizeof scale);
  return underflow ? Splat(0.0f) : y * scale;
}

// out == nullptr: the probabilities in place; else rounded to bf16 into out (x is left with the
// unnormalised exponentials).
void SoftmaxRow(float* x, int64_t n, Bf16* out) {
  const int64_t body = n / kLanes * kLanes;
  Vf vmax = Splat(-INFINITY);
  for (int64_t i = 0; i < body; i += kWidth) {
    const Vf v = Load(x + i);
    vmax = v > vmax ? v : vmax;
  }
  float mx = -INFINITY;
  for (int l = 0; l < kWidth; ++l) mx = vmax[l] > mx ? vmax[l] : mx;
  for (int64_t i = body; i < n; ++i) mx = x[i] > mx ? x[i] : mx;

  Block acc;
  for (Vf& a : acc.v) a = Splat(0.0f);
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
  // The 16 lane sums in a fixed tree: lane l + lane l + 8, then + 4, then + 2, then + 1.
  float lanes[kLanes];
  for (int j = 0; j < kVectors; ++j) Store(lanes + j * kWidth, acc.v[j]);
  for (int half = kLanes / 2; half >= 1; half /= 2) {
    for (int l = 0; l < half; ++l) lanes[l] = lanes[l] + lanes[l + half];
  }
  const float inv = 1.0f / lanes[0];
  if (out != nullptr) {
    for (int64_t i = 0; i < body; i += kWidth) StoreBf16(out + i, Load(x + i) * inv);
    for (int64_t i = body; i < n; ++i) out[i] = RoundBf16(x[i] * inv);
    return;
  }
  for (int64_t i = 0; i < body; i += kWidth) Store(x + i, Load(x + i) * inv);
  for (int64_t i = body; i < n; ++i) x[i] *= inv;
}

void SoftmaxRows(float* x, int64_t ld, int64_t rows, int64_t cols, Bf16* out, int64_t ldo) {
  for (int64_t r = 0; r < rows; ++r) {
    SoftmaxRow(x + r * ld, cols, out != nullptr ? out + r * ldo : nullptr);
  }
}
