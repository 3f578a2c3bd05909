// See octave_decimator.h.
#include "common/chroma/octave_decimator.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

#include <immintrin.h>

#include "common/audio/resample.h"
#include "common/base/simd.h"

namespace lodge::chroma {
namespace {

constexpr double kRatio = 0.5;
constexpr int kLanes = 32;  // outputs per block (8 AVX chains of 4)

// The fixed taps at ratio 1/2: w[i] = h[i * step] * ratio, step = int(float32(0.5) * P).
struct HalvingTaps {
  std::vector<double> w;  // w[0..n_left-1] left wing; right wing tap i uses w[i + 1]
  int n_left = 0;         // taps at frac 0: (nwin - 0) / step
  int n_right = 0;        // taps at frac 0.5: (nwin - step) / step
};

const HalvingTaps& Taps() {
  static const HalvingTaps taps = [] {
    const audio::SincFilter& f = audio::GetSincFilter(audio::ResampleFilter::kKaiserFast);
    const auto nwin = static_cast<int64_t>(f.half_window.size());
    const double scale = static_cast<double>(static_cast<float>(kRatio));
    const auto step = static_cast<int64_t>(scale * f.samples_per_crossing);
    HalvingTaps t;
    t.n_left = static_cast<int>(nwin / step);
    t.n_right = static_cast<int>((nwin - step) / step);
    t.w.resize(std::max(t.n_left, t.n_right + 1));
    for (size_t i = 0; i < t.w.size(); ++i) t.w[i] = f.half_window[i * step] * kRatio;
    return t;
  }();
  return taps;
}

// One tap with resampy's rounding: float32(acc + w * x), the sum formed in double.
inline float Tap(float acc, double w, float x) {
  return static_cast<float>(static_cast<double>(acc) + w * static_cast<double>(x));
}

// Output t computed alone (any t, bounds-checked tap counts).
float OneOutput(const HalvingTaps& k, const float* x, int64_t n, int64_t t) {
  const int64_t c = 2 * t;
  const int64_t count_l = std::min<int64_t>(c + 1, k.n_left);
  const int64_t count_r = std::max<int64_t>(0, std::min<int64_t>(n - c - 1, k.n_right));
  float acc = 0.0f;
  for (int64_t i = 0; i < count_l; ++i) acc = Tap(acc, k.w[i], x[c - i]);
  for (int64_t i = 0; i < count_r; ++i) acc = Tap(acc, k.w[i + 1], x[c + 1 + i]);
  return acc;
}

// kLanes interior outputs t..t+kLanes-1 in lockstep, each with resampy's tap order.
// Left wing: tap i reads x[2(t+l) - i] = even[t+l-j] (i = 2j) or odd[t+l-j-1] (i = 2j+1).
// Right wing: tap i reads x[2(t+l) + 1 + i] = odd[t+l+j] (i = 2j) or even[t+l+j+1] (i = 2j+1).
inline const float* LeftSource(const float* even, const float* odd, int64_t t, int i) {
  return (i % 2 == 0) ? even + (t - i / 2) : odd + (t - i / 2 - 1);
}
inline const float* RightSource(const float* even, const float* odd, int64_t t, int i) {
  return (i % 2 == 0) ? odd + (t + i / 2) : even + (t + i / 2 + 1);
}

void BlockScalar(const HalvingTaps& k, const float* even, const float* odd, int64_t t,
                 float* out) {
  float acc[kLanes] = {};
  for (int i = 0; i < k.n_left; ++i) {
    const float* src = LeftSource(even, odd, t, i);
    for (int l = 0; l < kLanes; ++l) acc[l] = Tap(acc[l], k.w[i], src[l]);
  }
  for (int i = 0; i < k.n_right; ++i) {
    const float* src = RightSource(even, odd, t, i);
    for (int l = 0; l < kLanes; ++l) acc[l] = Tap(acc[l], k.w[i + 1], src[l]);
  }
  for (int l = 0; l < kLanes; ++l) out[l] = acc[l];
}

// The same with AVX (compiled for AVX2, run when the CPU has it: common/base/simd.h): kLanes / 4
// independent chains of 4 lanes hide the add/convert latency. Each accumulator holds float32
// values exactly in double; every tap rounds back to float.
LODGE_SIMD_BEGIN_AVX2
void BlockAvx(const HalvingTaps& k, const float* even, const float* odd, int64_t t, float* out) {
  constexpr int kChains = kLanes / 4;
  __m256d acc[kChains];
  for (int c = 0; c < kChains; ++c) acc[c] = _mm256_setzero_pd();
  auto tap = [&acc](double w, const float* src) {
    const __m256d wv = _mm256_set1_pd(w);
    for (int c = 0; c < kChains; ++c) {
      const __m256d xv = _mm256_cvtps_pd(_mm_loadu_ps(src + 4 * c));
      acc[c] = _mm256_cvtps_pd(_mm256_cvtpd_ps(_mm256_add_pd(acc[c], _mm256_mul_pd(wv, xv))));
    }
  };
  for (int i = 0; i < k.n_left; ++i) tap(k.w[i], LeftSource(even, odd, t, i));
  for (int i = 0; i < k.n_right; ++i) tap(k.w[i + 1], RightSource(even, odd, t, i));
  for (int c = 0; c < kChains; ++c) _mm_storeu_ps(out + 4 * c, _mm256_cvtpd_ps(acc[c]));
}
LODGE_SIMD_END

}  // namespace

StatusOr<std::vector<float>> HalveKaiserFast(std::span<const float> y,
                                             [[maybe_unused]] int num_threads) {
  // With AVX-512 the general resampler's exact-phase kernel (resample.h) is about 2x faster than
  // the blocks below on this ratio, and bit-identical (tested).
  if (ActiveSimdLevel() >= SimdLevel::kAvx512 && y.size() >= 2) {
    audio::ResampleOptions o;
    o.filter = audio::ResampleFilter::kKaiserFast;
    o.num_threads = num_threads;
    return audio::LibrosaResample(y.data(), static_cast<int64_t>(y.size()), 2.0, 1.0,
                                  /*scale=*/true, o);
  }
  return internal::HalveKaiserFastWith(y, /*use_simd=*/ActiveSimdLevel() >= SimdLevel::kAvx2);
}

namespace internal {

StatusOr<std::vector<float>> HalveKaiserFastWith(std::span<const float> y, bool use_simd) {
  const auto n = static_cast<int64_t>(y.size());
  if (n < 2) {
    return InvalidArgumentError("octave halving: input signal length=" + std::to_string(n) +
                                " is too small to resample by 1/2");
  }
  const HalvingTaps& k = Taps();
  const int64_t n_out = n / 2;            // resampy: int(n * 0.5)
  const int64_t n_fixed = (n + 1) / 2;    // librosa fix_length: ceil(n * 0.5)
  std::vector<float> out(n_fixed, 0.0f);
  const float* x = y.data();
  const bool avx = use_simd && ActiveSimdLevel() >= SimdLevel::kAvx2;

  // Deinterleaved input: even[m] = x[2m], odd[m] = x[2m + 1].
  std::vector<float> even((n + 1) / 2), odd(n / 2);
  for (int64_t m = 0; m < n / 2; ++m) {
    even[m] = x[2 * m];
    odd[m] = x[2 * m + 1];
  }
  if (n % 2) even[n / 2] = x[n - 1];

  // Interior outputs have all taps: 2t + 1 >= n_left and n - 2t - 1 >= n_right.
  const int64_t t_lo = std::min<int64_t>(n_out, k.n_left / 2);
  const int64_t right_room = n - 1 - k.n_right;  // full right wing iff 2t <= right_room
  const int64_t t_hi =
      right_room < 0 ? t_lo : std::clamp<int64_t>(right_room / 2 + 1, t_lo, std::max(t_lo, n_out));
  for (int64_t t = 0; t < t_lo; ++t) out[t] = OneOutput(k, x, n, t);
  int64_t t = t_lo;
  for (; t + kLanes <= t_hi; t += kLanes) {
    if (avx) {
      BlockAvx(k, even.data(), odd.data(), t, out.data() + t);
      continue;
    }
    BlockScalar(k, even.data(), odd.data(), t, out.data() + t);
  }
  for (; t < n_out; ++t) out[t] = OneOutput(k, x, n, t);

  // librosa resample(scale=True): y_hat /= np.sqrt(ratio), in float32.
  const auto s = static_cast<float>(std::sqrt(kRatio));
  for (float& v : out) v /= s;
  return out;
}

}  // namespace internal
}  // namespace lodge::chroma
