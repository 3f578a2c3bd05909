// librosa 0.7.2 chroma_cqt / chroma_cens; see chroma_cens.h.
#include "common/chroma/chroma_cens.h"

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "common/audio/stft.h"
#include "common/base/huge_pages.h"
#include "common/chroma/tuning.h"

namespace lodge::chroma {
namespace {

// scipy get_window('hann', n, fftbins=False): symmetric, 0.5 + 0.5 cos(linspace(-pi, pi, n)).
std::vector<double> SymmetricHann(int n) {
  const std::vector<double> fac =
      audio::Linspace(-3.14159265358979323846, 3.14159265358979323846, n);
  std::vector<double> w(n);
  for (int i = 0; i < n; ++i) w[i] = 0.5 + 0.5 * std::cos(fac[i]);
  return w;
}

// util.normalize(norm=p, axis=0) of each frame (row of the (T, 12) layout), p = 1 or 2.
void NormalizeRows(MatrixRMd* m, int p) {
  const double tiny = std::numeric_limits<double>::min();
  for (int64_t t = 0; t < m->rows(); ++t) {
    double length = 0;
    if (p == 1) {
      for (int64_t c = 0; c < m->cols(); ++c) length += std::abs((*m)(t, c));
    } else {
      for (int64_t c = 0; c < m->cols(); ++c) length += (*m)(t, c) * (*m)(t, c);
      length = std::sqrt(length);
    }
    if (length < tiny) continue;  // small norms are replaced by 1: the frame is unchanged
    for (int64_t c = 0; c < m->cols(); ++c) (*m)(t, c) /= length;
  }
}

}  // namespace

MatrixRMd FoldChroma(const Eigen::Ref<const MatrixRMd>& cqt_mag) {
  LODGE_CHECK(cqt_mag.rows() % kNumChroma == 0, "CQT rows %lld not a multiple of 12",
              static_cast<long long>(cqt_mag.rows()));
  const int64_t n_frames = cqt_mag.cols();
  MatrixRMd chroma = MatrixRMd::Zero(n_frames, kNumChroma);
  for (int64_t b = 0; b < cqt_mag.rows(); ++b) {
    const int c = static_cast<int>(b % kNumChroma);
    for (int64_t t = 0; t < n_frames; ++t) chroma(t, c) += cqt_mag(b, t);
  }
  return chroma;
}

MatrixRMd CensFromChroma(const MatrixRMd& chroma) {
  // L1-normalised, then quantised in place (each value depends only on itself).
  MatrixRMd quant = chroma;
  NormalizeRows(&quant, 1);
  const int64_t n_frames = quant.rows();
  const int64_t n_chroma = quant.cols();
  for (int64_t t = 0; t < n_frames; ++t) {
    for (int64_t c = 0; c < n_chroma; ++c) {
      const double x = quant(t, c);
      double q = 0.0;
      for (double step : kCensQuantSteps) {
        if (x > step) q += kCensQuantWeight;
      }
      quant(t, c) = q;
    }
  }
  // win = get_window('hann', 41 + 2, fftbins=False); win /= sum(win); convolve2d 'same', fill 0.
  std::vector<double> win = SymmetricHann(kCensSmoothLength + 2);
  double sum = 0;
  for (double w : win) sum += w;
  for (double& w : win) w /= sum;
  const int half = static_cast<int>(win.size()) / 2;
  MatrixRMd cens = MatrixRMd::Zero(n_frames, n_chroma);
  for (int64_t t = 0; t < n_frames; ++t) {
    for (int j = -half; j <= half; ++j) {
      const int64_t s = t + j;
      if (s < 0 || s >= n_frames) continue;
      const double w = win[half - j];
      for (int64_t c = 0; c < n_chroma; ++c) cens(t, c) += quant(s, c) * w;
    }
  }
  NormalizeRows(&cens, 2);
  return cens;
}

namespace {

Status CheckArgs(std::span<const float> y, double sr, int hop) {
  if (y.empty()) return InvalidArgumentError("chroma_cens: empty signal");
  if (!(sr > 0) || !std::isfinite(sr) || hop <= 0) {
    return InvalidArgumentError("chroma_cens: sample rate and hop must be positive (sr " +
                                std::to_string(sr) + ", hop " + std::to_string(hop) + ")");
  }
  return OkStatus();
}

// |CQT| from result->tuning, then the fold and CENS.
Status FinishFromTuning(std::span<const float> y, double sr, int hop, ChromaCensResult* result,
                        int num_threads = 1) {
  StatusOr<std::shared_ptr<const CqtFilterbank>> fb =
      CqtFilterbank::Create(sr, hop, TunedFmin(kC1Hz, result->tuning, kNumChroma),
                            kChromaOctaves * kNumChroma, kNumChroma);
  if (!fb.ok()) return fb.status().WithContext("chroma_cens");
  result->cqt_mag.resize((*fb)->n_bins(), CqtFrames(**fb, static_cast<int64_t>(y.size())));
  if (Status s = CqtMagnitudeInto(**fb, y, num_threads, result->cqt_mag); !s.ok()) {
    return s.WithContext("chroma_cens");
  }
  result->chroma = FoldChroma(result->cqt_mag);
  result->cens = CensFromChroma(result->chroma);
  return OkStatus();
}

}  // namespace

StatusOr<ChromaCensResult> ChromaCensDetailed(std::span<const float> y, double sr, int hop,
                                              const MatrixRM* stft_magnitude) {
  if (Status s = CheckArgs(y, sr, hop); !s.ok()) return s;
  ChromaCensResult result;
  if (stft_magnitude != nullptr) {
    const int64_t frames = 1 + static_cast<int64_t>(y.size()) / kTuningHop;
    if (stft_magnitude->rows() != frames || stft_magnitude->cols() != kTuningNfft / 2 + 1) {
      return InvalidArgumentError(
          "chroma_cens: the given |STFT| is " + std::to_string(stft_magnitude->rows()) + "x" +
          std::to_string(stft_magnitude->cols()) + ", expected " + std::to_string(frames) + "x" +
          std::to_string(kTuningNfft / 2 + 1) + " (n_fft 2048, hop 512)");
    }
    result.tuning = EstimateTuningFromMagnitude(*stft_magnitude, sr, kTuningNfft, kNumChroma);
  } else {
    StatusOr<double> tuning = EstimateTuning(y, sr, kNumChroma);
    if (!tuning.ok()) return tuning.status().WithContext("chroma_cens");
    result.tuning = *tuning;
  }
  if (Status s = FinishFromTuning(y, sr, hop, &result); !s.ok()) return s;
  return result;
}

StatusOr<MatrixRMd> ChromaCensWithTuning(std::span<const float> y, double sr, int hop,
                                         double tuning, int num_threads) {
  if (Status s = CheckArgs(y, sr, hop); !s.ok()) return s;
  // As FinishFromTuning, with the |CQT| in huge-page scratch (CqtMagnitudeInto: same values).
  StatusOr<std::shared_ptr<const CqtFilterbank>> fb = CqtFilterbank::Create(
      sr, hop, TunedFmin(kC1Hz, tuning, kNumChroma), kChromaOctaves * kNumChroma, kNumChroma);
  if (!fb.ok()) return fb.status().WithContext("chroma_cens");
  const int64_t frames = CqtFrames(**fb, static_cast<int64_t>(y.size()));
  HugeBuffer<double> buf(static_cast<size_t>((*fb)->n_bins() * frames));
  Eigen::Map<MatrixRMd> mag(buf.data(), (*fb)->n_bins(), frames);
  if (Status s = CqtMagnitudeInto(**fb, y, num_threads, mag); !s.ok()) {
    return s.WithContext("chroma_cens");
  }
  return CensFromChroma(FoldChroma(mag));
}

StatusOr<MatrixRMd> ChromaCens(std::span<const float> y, double sr, int hop,
                               const MatrixRM* stft_magnitude) {
  StatusOr<ChromaCensResult> r = ChromaCensDetailed(y, sr, hop, stft_magnitude);
  if (!r.ok()) return r.status();
  return std::move(r->cens);
}

}  // namespace lodge::chroma
