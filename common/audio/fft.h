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
// RealFftBatch(n): the same real forward transform for power-of-two n >= 4, on kLanes = 8 frames
// at once, each frame in its own SIMD lane (no operation mixes lanes, so a frame's result does
// not depend on which lane or batch it is computed in). Algorithm: the n/2-point complex FFT of
// z[m] = x[2m] + i x[2m+1] (iterative radix-2 decimation in time, twiddles exp(-2 pi i k/(n/2))
// from cos/sin of each index), then the usual even/odd split X[k] = E[k] + exp(-2 pi i k/n) O[k].
// float64 throughout; error ~1e-16 relative like numpy's pocketfft (not bit-identical to it or to
// kissfft; tested against a direct DFT). Hand-written because the library paths are slow here:
// Eigen's kissfft transforms one frame at a time in scalar complex<double> arithmetic (libgcc's
// __muldc3 for every twiddle product), ~20 us per 2048-point frame on this machine, and the
// STFTs of one song are ~13 000 such frames; the lane layout vectorises with no shuffles.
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
