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
// RealFftBatch(n): the same real forward transform (Eigen's FFT, one frame per lane) for
// power-of-two n >= 4 on kLanes = 8 frames held in SIMD-lane layout, so the STFT's windowing
// before it and the float32 magnitude after it run 8 frames at once with no shuffles; a
// frame's result does not depend on its lane or batch. The transform itself is the library's:
// fft.cc is compiled with -fcx-limited-range, which drops the C99 Annex G inf/NaN recovery call
// after each complex product (the finite results are the same formula, bit for bit), a call
// in kissfft's innermost loop.
// Layouts: input()[i * kLanes + l] = sample i of frame l; Forward's out[l * num_bins() + k] =
// bin k of frame l.
//
// Thread safety: an instance holds its plan and scratch buffers and must not be used from two
// threads at once; create one per thread (construction is cheap next to a long transform run).
#ifndef LODGE_COMMON_AUDIO_FFT_H_
#define LODGE_COMMON_AUDIO_FFT_H_

#include <complex>
#include <cstdint>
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

class RealFftBatch {
 public:
  static constexpr int kLanes = 8;
  // n: a power of two >= 4 (LODGE_CHECK).
  explicit RealFftBatch(int n);
  ~RealFftBatch();
  RealFftBatch(const RealFftBatch&) = delete;
  RealFftBatch& operator=(const RealFftBatch&) = delete;

  static bool Supports(int n) { return n >= 4 && (n & (n - 1)) == 0; }
  int size() const { return n_; }
  int num_bins() const { return n_ / 2 + 1; }
  // The n x kLanes input of the next Forward() (see the layout above).
  double* input();
  // Transforms the kLanes frames in input(); out: kLanes * num_bins() values.
  void Forward(std::complex<double>* out);
  // The same transform, stored as numpy's np.abs of the complex64 value: re, im rounded to
  // float32, then float32(sqrt(double(re)^2 + double(im)^2)), which is exactly glibc's hypotf
  // (>= 2.35; checked on 2e8 random finite pairs) that numpy's npy_hypotf calls. Lane layout:
  // bin k of frame l goes to lanes[k * kLanes + l] (num_bins() * kLanes values).
  void ForwardMagnitude(float* lanes);

 private:
  void Transform();
  template <typename Emit>
  void Split(Emit&& emit);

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
