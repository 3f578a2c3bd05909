#include "common/audio/fft.h"

#include <unsupported/Eigen/FFT>

#include <algorithm>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif
#include <cmath>

#include "common/base/check.h"

namespace lodge::audio {

struct RealFft::Impl {
  Eigen::FFT<double> fft;
  std::vector<double> in;
  std::vector<std::complex<double>> out;
};

RealFft::RealFft(int n) : n_(n), impl_(std::make_unique<Impl>()) {
  LODGE_CHECK(n >= 1, "RealFft size %d", n);
  impl_->fft.SetFlag(Eigen::FFT<double>::HalfSpectrum);
  impl_->in.resize(static_cast<size_t>(n));
  impl_->out.resize(static_cast<size_t>(n));
}
RealFft::~RealFft() = default;

void RealFft::Forward(const double* in, std::complex<double>* out) {
  std::copy(in, in + n_, impl_->in.begin());
  impl_->fft.fwd(impl_->out, impl_->in);  // HalfSpectrum: n/2 + 1 bins
  std::copy(impl_->out.begin(), impl_->out.begin() + num_bins(), out);
}

struct ComplexFft::Impl {
  Eigen::FFT<double> fft;
  std::vector<std::complex<double>> in, out;
};

ComplexFft::ComplexFft(int n) : n_(n), impl_(std::make_unique<Impl>()) {
  LODGE_CHECK(n >= 1, "ComplexFft size %d", n);
  impl_->in.resize(static_cast<size_t>(n));
  impl_->out.resize(static_cast<size_t>(n));
}
ComplexFft::~ComplexFft() = default;

void ComplexFft::Forward(const std::complex<double>* in, std::complex<double>* out) {
  std::copy(in, in + n_, impl_->in.begin());
  impl_->fft.fwd(impl_->out, impl_->in);
  std::copy(impl_->out.begin(), impl_->out.end(), out);
}

void ComplexFft::Inverse(const std::complex<double>* in, std::complex<double>* out) {
  std::copy(in, in + n_, impl_->in.begin());
  impl_->fft.inv(impl_->out, impl_->in);  // Eigen scales by 1/n by default (Unscaled flag off)
  std::copy(impl_->out.begin(), impl_->out.end(), out);
}

}  // namespace lodge::audio

namespace lodge::audio {
namespace {
typedef double V8d __attribute__((vector_size(64)));
typedef float V8f __attribute__((vector_size(32)));
static_assert(RealFftBatch::kLanes == 8);
}  // namespace

struct RealFftBatch::Impl {
  int half = 0;
  std::vector<double> in;         // n * 8
  std::vector<V8d> re, im;        // half rows of 8 lanes (bit-reversed, then in place)
  std::vector<int> load_from;     // load_from[pos] = m: row pos of the FFT input is z[m]
  std::vector<double> tw_re, tw_im;  // exp(-2 pi i k / half), k < half / 2
  std::vector<double> rt_re, rt_im;  // exp(-2 pi i k / n), k < half
};

RealFftBatch::RealFftBatch(int n) : n_(n), impl_(std::make_unique<Impl>()) {
  LODGE_CHECK(Supports(n), "RealFftBatch size %d is not a power of two >= 4", n);
  Impl& p = *impl_;
  const int h = n / 2;
  p.half = h;
  p.in.assign(static_cast<size_t>(n) * kLanes, 0.0);
  p.re.resize(h);
  p.im.resize(h);
  int bits = 0;
  while ((1 << bits) < h) ++bits;
  p.load_from.resize(h);
  for (int m = 0; m < h; ++m) {
    int r = 0;
    for (int b = 0; b < bits; ++b) r |= ((m >> b) & 1) << (bits - 1 - b);
    p.load_from[r] = m;
  }
  constexpr double kTwoPi = 6.283185307179586476925286766559;
  p.tw_re.resize(std::max(1, h / 2));
  p.tw_im.resize(std::max(1, h / 2));
  for (int k = 0; k < h / 2; ++k) {
    const double a = kTwoPi * k / h;
    p.tw_re[k] = std::cos(a);
    p.tw_im[k] = -std::sin(a);
  }
  p.rt_re.resize(h);
  p.rt_im.resize(h);
  for (int k = 0; k < h; ++k) {
    const double a = kTwoPi * k / n;
    p.rt_re[k] = std::cos(a);
    p.rt_im[k] = -std::sin(a);
  }
}
RealFftBatch::~RealFftBatch() = default;

double* RealFftBatch::input() { return impl_->in.data(); }

// The n/2-point complex FFT of the packed input; result in impl.re / impl.im (natural order).
void RealFftBatch::Transform() {
  Impl& p = *impl_;
  const int h = p.half;
  V8d* re = p.re.data();
  V8d* im = p.im.data();
  const double* in = p.in.data();
  // z[m] = x[2m] + i x[2m+1], stored at the bit-reversed position.
  for (int pos = 0; pos < h; ++pos) {
    const int m = p.load_from[pos];
    __builtin_memcpy(&re[pos], in + (2 * m) * kLanes, sizeof(V8d));
    __builtin_memcpy(&im[pos], in + (2 * m + 1) * kLanes, sizeof(V8d));
  }
  // Radix-2 stages; len 2 has the unit twiddle only.
  for (int s = 0; s < h; s += 2) {
    const V8d ar = re[s], ai = im[s], br = re[s + 1], bi = im[s + 1];
    re[s] = ar + br;
    im[s] = ai + bi;
    re[s + 1] = ar - br;
    im[s + 1] = ai - bi;
  }
  for (int len = 4; len <= h; len <<= 1) {
    const int hl = len / 2, step = h / len;
    for (int s = 0; s < h; s += len) {
      for (int j = 0; j < hl; ++j) {
        const double wr = p.tw_re[j * step], wi = p.tw_im[j * step];
        const int a = s + j, b = a + hl;
        const V8d tr = re[b] * wr - im[b] * wi;
        const V8d ti = re[b] * wi + im[b] * wr;
        const V8d ar = re[a], ai = im[a];
        re[b] = ar - tr;
        im[b] = ai - ti;
        re[a] = ar + tr;
        im[a] = ai + ti;
      }
    }
  }
}

// X[k] = E[k] + exp(-2 pi i k / n) O[k], E/O from Z[k] and conj(Z[h - k]); calls
// emit(k, re, im) for k = 0..h with the 8 lanes' bin k.
template <typename Emit>
void RealFftBatch::Split(Emit&& emit) {
  Impl& p = *impl_;
  const int h = p.half;
  const V8d* re = p.re.data();
  const V8d* im = p.im.data();
  const V8d zero = {};
  emit(0, re[0] + im[0], zero);
  for (int k = 1; k < h; ++k) {
    const V8d zr = re[k], zi = im[k], cr = re[h - k], ci = -im[h - k];
    const V8d er = 0.5 * (zr + cr), ei = 0.5 * (zi + ci);
    const V8d or_ = 0.5 * (zi - ci), oi = -0.5 * (zr - cr);
    const double wr = p.rt_re[k], wi = p.rt_im[k];
    const V8d xr = er + (or_ * wr - oi * wi);
    const V8d xi = ei + (or_ * wi + oi * wr);
    emit(k, xr, xi);
  }
  emit(h, re[0] - im[0], zero);
}

void RealFftBatch::Forward(std::complex<double>* out) {
  Transform();
  const int nb = num_bins();
  Split([&](int k, const V8d& xr, const V8d& xi) {
    for (int l = 0; l < kLanes; ++l) out[l * nb + k] = std::complex<double>(xr[l], xi[l]);
  });
}

void RealFftBatch::ForwardMagnitude(float* lanes) {
  Transform();
  Split([&](int k, const V8d& xr, const V8d& xi) {
    const V8f fr = __builtin_convertvector(xr, V8f), fi = __builtin_convertvector(xi, V8f);
    const V8d dr = __builtin_convertvector(fr, V8d), di = __builtin_convertvector(fi, V8d);
    const V8d sq = dr * dr + di * di;
    V8d root;
#if defined(__AVX512F__)
    // GCC 12 reports a false -Wuninitialized inside avx512fintrin.h's _mm512_sqrt_pd.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
    root = reinterpret_cast<V8d>(_mm512_sqrt_pd(reinterpret_cast<__m512d>(sq)));
#pragma GCC diagnostic pop
#else
    for (int l = 0; l < kLanes; ++l) root[l] = std::sqrt(sq[l]);
#endif
    const V8f mag = __builtin_convertvector(root, V8f);
    __builtin_memcpy(lanes + static_cast<int64_t>(k) * kLanes, &mag, sizeof mag);
  });
}

}  // namespace lodge::audio
