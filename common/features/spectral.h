// power_to_db and MFCC as librosa 0.7.2 computes them (spec features-metrics.md §2.4).
//
// PowerToDb: dB = 10 * log10(max(amin, S)) - 10 * log10(max(amin, ref)), in float32 (amin 1e-10,
// ref 1.0, so the second term is 0), then dB = max(dB, max(dB) - top_db) with the max over the
// **whole matrix** (all frames and bands of the analysed signal), top_db 80.
// Mfcc: DCT-II along the mel axis with orthonormal scaling (scipy.fftpack.dct norm='ortho'):
// c_k = s_k * sum_n dB[n] cos(pi k (2n + 1) / (2N)), s_0 = sqrt(1/N), s_k = sqrt(2/N), k < n_mfcc;
// computed in float64 and rounded to float32 (scipy runs it in float32; the difference is at
// the 1e-7 relative level). No liftering.
//
// Layouts: frame-major (T, n_mels) in, (T, n_mfcc) out.
// Hand-written (a few lines each; matching librosa's float32 rounding is the point).
// Thread safety: pure functions.
#ifndef LODGE_COMMON_FEATURES_SPECTRAL_H_
#define LODGE_COMMON_FEATURES_SPECTRAL_H_

#include "common/base/tensor.h"

namespace lodge::features {

struct PowerToDbOptions {
  double ref = 1.0;      // librosa default
  double amin = 1e-10;   // librosa default
  double top_db = 80.0;  // librosa default; <= 0 disables the floor
};

// In place on a float32 (T, bands) power matrix (or any contiguous one, e.g. a Map).
void PowerToDb(MatrixRM* s, const PowerToDbOptions& options = {});
void PowerToDb(Eigen::Ref<MatrixRM> s, const PowerToDbOptions& options = {});

// (T, n_mels) dB -> (T, n_mfcc), DCT-II ortho; each coefficient summed over the bands in order
// in float64 (all coefficients of a frame at once, in SIMD lanes).
MatrixRM Mfcc(const Eigen::Ref<const MatrixRM>& db, int n_mfcc = 20);

}  // namespace lodge::features

#endif  // LODGE_COMMON_FEATURES_SPECTRAL_H_
