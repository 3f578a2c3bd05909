// FFT wrapper: Eigen's <unsupported/Eigen/FFT> (kissfft backend, BSD-style licence) in double
// precision, which tracks numpy's float64 pocketfft to ~1e-16 relative. (FFTW is GPL, so not
// used: this project is Apache-2.0.)
//
// RealFft(n): forward real -> complex half spectrum, n/2 + 1 bins, unnormalised
//   (numpy.fft.rfft / the first n/2+1 bins of numpy.fft.fft). Any n >= 1 (fastest for
//   products of small primes).
// ComplexFft(n): forward (e^{-2 pi i k m / n}, unnormalised, numpy.fft.fft) and inverse
//   (scaled by 1/n, numpy.fft.ifft).
//
// Thread safety: an instance holds its plan and scratch buffers and must not be used from two
// threads at once; create one per thread (construction is cheap next to a long transform run).
#ifndef LODGE_COMMON_AUDIO_FFT_H_
#define LODGE_COMMON_AUDIO_FFT_H_

#include <complex>
#include <memory>
#include <vector>

namespace lodge::audio {

class RealFft {
 public:
  explicit RealFft(int n);
  ~RealFft();
  RealFft(const RealFft&) = delete;
  RealFft& operator=(const RealFft&) = delete;

  int size() const { return n_; }
  int num_bins() const { return n_ / 2 + 1; }
  // in: n values; out: n/2 + 1 bins.
  void Forward(const double* in, std::complex<double>* out);

 private:
  struct Impl;
  int n_;
  std::unique_ptr<Impl> impl_;
};

class ComplexFft {
 public:
  explicit ComplexFft(int n);
  ~ComplexFft();
  ComplexFft(const ComplexFft&) = delete;
  ComplexFft& operator=(const ComplexFft&) = delete;

  int size() const { return n_; }
  // in, out: n values each (may not alias).
  void Forward(const std::complex<double>* in, std::complex<double>* out);
  void Inverse(const std::complex<double>* in, std::complex<double>* out);

 private:
  struct Impl;
  int n_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lodge::audio

#endif  // LODGE_COMMON_AUDIO_FFT_H_
