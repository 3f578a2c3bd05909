#include "common/audio/fft.h"

#include <algorithm>
#include <unsupported/Eigen/FFT>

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
  Eigen::FFT<double> fft;     // HalfSpectrum: n/2 + 1 bins per frame
  std::vector<double> in;     // n * 8 (lane layout)
  std::vector<double> frame;  // one lane, contiguous
  std::vector<std::complex<double>> bins;
  std::vector<V8d> re, im;  // n/2 + 1 rows of 8 lanes
};

RealFftBatch::RealFftBatch(int n) : n_(n), impl_(std::make_unique<Impl>()) {
  LODGE_CHECK(Supports(n), "RealFftBatch size %d is not a power of two >= 4", n);
  Impl& p = *impl_;
  p.fft.SetFlag(Eigen::FFT<double>::HalfSpectrum);
  p.in.assign(static_cast<size_t>(n) * kLanes, 0.0);
  p.frame.resize(static_cast<size_t>(n));
  p.bins.resize(static_cast<size_t>(n));
  p.re.resize(static_cast<size_t>(n / 2 + 1));
  p.im.resize(static_cast<size_t>(n / 2 + 1));
}
RealFftBatch::~RealFftBatch() = default;

double* RealFftBatch::input() { return impl_->in.data(); }

// Each lane through Eigen's FFT; the bins back into lane rows.
void RealFftBatch::Transform() {
  Impl& p = *impl_;
  const int nb = num_bins();
  for (int l = 0; l < kLanes; ++l) {
    for (int i = 0; i < n_; ++i)
      p.frame[static_cast<size_t>(i)] = p.in[static_cast<size_t>(i) * kLanes + l];
    p.fft.fwd(p.bins, p.frame);
    for (int k = 0; k < nb; ++k) {
      p.re[static_cast<size_t>(k)][l] = p.bins[static_cast<size_t>(k)].real();
      p.im[static_cast<size_t>(k)][l] = p.bins[static_cast<size_t>(k)].imag();
    }
  }
}

template <typename Emit>
void RealFftBatch::Split(Emit&& emit) {
  for (int k = 0; k < num_bins(); ++k)
    emit(k, impl_->re[static_cast<size_t>(k)], impl_->im[static_cast<size_t>(k)]);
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
