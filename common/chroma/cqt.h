// Constant-Q transform magnitude equal to librosa 0.7.2 `np.abs(cqt(y, sr, hop_length, fmin,
// n_bins, bins_per_octave, tuning=<given>, filter_scale=1, norm=1, sparsity=0.01, window='hann',
// scale=True, pad_mode='reflect'))` as used by chroma_cens (spec features-metrics.md §2.9 (b)).
//
// Filterbank (built once per (sr, hop, fmin, n_bins, bins_per_octave), immutable, shareable):
// Q = 1 / (2^(1/bpo) - 1); for the top octave's bpo bins at sr, lengths l_k = Q sr / f_k; filter k
// is exp(2 pi i f_k n / sr) * periodic_hann(m), n = floor(-l/2) .. floor(l/2)-1, divided by its
// L1 norm, stored as complex64, centred in N = 2^ceil(log2(max l)) zeros, scaled by l_k / N,
// FFT'd (bins 0..N/2) and sparsified row-wise (1% of the L1 mass dropped). 0.7.2 reuses that
// one basis for every octave, multiplied by sqrt(2) once more per octave.
// Octave i (0 = top) is basis_i * STFT(y_i, N, hop / 2^i, rectangular window, centred, reflect),
// y_0 = y and y_{i+1} = resample(y_i, 2, 1, 'kaiser_fast', scale=True); responses are stacked
// low -> high, trimmed to the shortest frame count, divided by sqrt(l_k) (lengths at sr, all
// n_bins) and taken in magnitude.
//
// Not implemented (Unimplemented errors from Create): librosa's kaiser_best first octave and its
// early downsampling, which cqt() only uses when the top octave nears Nyquist or hop has more
// factors of 2 than the octaves need; neither happens at sr 15360 / hop 512 / 7 octaves.
// Products: the sparse basis (about 9 non-zeros per row of 65) times the complex64 STFT column,
// accumulated in complex double (scipy csr.dot upcasts the same way).
// Signals shorter than 2^(n_octaves-1) samples cannot be halved often enough: InvalidArgument
// (librosa raises ParameterError there too).
//
// Layout: CqtMagnitude returns (n_bins, T) row-major double, row 0 = fmin (librosa's layout).
// Thread-safety: CqtFilterbank is immutable after Create (share it); the functions are
// reentrant.
#ifndef LODGE_COMMON_CHROMA_CQT_H_
#define LODGE_COMMON_CHROMA_CQT_H_

#include <Eigen/Core>
#include <complex>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <vector>

#include "common/base/status.h"
#include "common/base/tensor.h"

namespace lodge::chroma {

// librosa 0.7.2 cqt defaults used by chroma_cqt/chroma_cens.
inline constexpr double kCqtSparsity = 0.01;                // cqt(sparsity=0.01)
inline constexpr double kHannBandwidth = 1.50018310546875;  // filters.WINDOW_BANDWIDTHS['hann']
inline constexpr double kC1Hz = 32.703195662574764;         // note_to_hz('C1') = 440*2^(-45/12)

// fmin * 2^(tuning / bins_per_octave) (librosa cqt: tuning in fractions of a bin).
double TunedFmin(double fmin, double tuning, int bins_per_octave);

// One row of a sparse complex matrix (compressed: column indices and values).
struct SparseRow {
  std::vector<int> cols;
  std::vector<std::complex<double>> values;
};

class CqtFilterbank {
 public:
  // Errors: non-positive sr/hop/fmin/n_bins/bpo, a pass band beyond Nyquist, or hop not divisible
  // by 2^(n_octaves-1), or a configuration that would need librosa's early downsampling (not
  // implemented; it does not occur at sr 15360 / hop 512).
  static StatusOr<std::shared_ptr<const CqtFilterbank>> Create(double sr, int hop, double fmin,
                                                               int n_bins, int bins_per_octave);

  double sr() const { return sr_; }
  int hop() const { return hop_; }
  double fmin() const { return fmin_; }
  int n_bins() const { return n_bins_; }
  int bins_per_octave() const { return bpo_; }
  int n_octaves() const { return n_octaves_; }
  int n_fft() const { return n_fft_; }
  // Sparse FFT basis of octave i (bpo rows, n_fft/2+1 columns), i.e. the top-octave basis times
  // sqrt(2)^i (repeated multiplication, as 0.7.2 does in place).
  const std::vector<SparseRow>& basis(int octave) const { return bases_[octave]; }
  // constant_q_lengths(sr, fmin, n_bins): the scale divisor sqrt(l_k) uses these.
  const std::vector<double>& lengths() const { return lengths_; }

 private:
  CqtFilterbank() = default;
  double sr_ = 0;
  int hop_ = 0;
  double fmin_ = 0;
  int n_bins_ = 0;
  int bpo_ = 0;
  int n_octaves_ = 0;
  int n_fft_ = 0;
  std::vector<std::vector<SparseRow>> bases_;
  std::vector<double> lengths_;
};

// The octave decimation between CQT octaves: librosa 0.7.2 `resample(y, 2, 1,
// res_type='kaiser_fast', scale=True)` (resampy kaiser_fast, fix_length to ceil(n/2), divided
// by sqrt(0.5)).
using OctaveDecimator = std::function<StatusOr<std::vector<float>>(std::span<const float>)>;
// The default decimator: lodge::audio::LibrosaResample(y, 2, 1, scale=true, kaiser_fast), whose
// exact-phase lane kernel is the 2:1 fast path (resample.h); each halving split over num_threads
// threads (same result).
OctaveDecimator KaiserFastOctaveDecimator(int num_threads = 1);

// Filter response of one octave: (bpo, 1 + len(y_oct)/hop_oct) complex, row r = bin
// (n_octaves-1-octave)*bpo + r of the final CQT (before the sqrt(l) scale and trimming).
using ComplexMatrixD = Eigen::Matrix<std::complex<double>, Eigen::Dynamic, Eigen::Dynamic>;
// Errors: the STFT's (empty signal).
Status OctaveResponse(const CqtFilterbank& fb, int octave, std::span<const float> y_oct,
                      ComplexMatrixD* out);

// |CQT| (n_bins, T). Errors: empty or non-finite y, a signal too short for the octaves, or a
// decimator error.
// The frame count CqtMagnitude gives for a signal of n >= 1 samples (its shortest octave's).
int64_t CqtFrames(const CqtFilterbank& fb, int64_t n);

// CqtMagnitude with the default decimator, into mag (n_bins x CqtFrames(fb, y.size())): the
// halvings are written into one buffer and each octave's STFT frames are projected as they are
// computed (no STFT or response matrix is stored). The same values as CqtMagnitude (tested);
// num_threads as there. Same errors.
Status CqtMagnitudeInto(const CqtFilterbank& fb, std::span<const float> y, int num_threads,
                        Eigen::Ref<MatrixRMd> mag);

// The octave halvings run in sequence; the octave responses are split over num_threads threads
// (the result does not depend on it).
StatusOr<MatrixRMd> CqtMagnitude(const CqtFilterbank& fb, std::span<const float> y,
                                 const OctaveDecimator& decimate = KaiserFastOctaveDecimator(),
                                 int num_threads = 1);

}  // namespace lodge::chroma

#endif  // LODGE_COMMON_CHROMA_CQT_H_
