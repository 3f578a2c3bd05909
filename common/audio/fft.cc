#include "common/audio/fft.h"

#include <unsupported/Eigen/FFT>

#include <algorithm>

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
