#include "common/audio/stft.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "common/audio/fft.h"
#include "common/base/huge_pages.h"
#include "common/base/parallel_for.h"

namespace lodge::audio {

std::vector<double> Linspace(double start, double stop, int64_t num) {
  std::vector<double> out;
  if (num <= 0) return out;
  out.resize(static_cast<size_t>(num));
  if (num == 1) {
    out[0] = start;
    return out;
  }
  const double div = static_cast<double>(num - 1);
  const double delta = stop - start;
  const double step = delta / div;
  for (int64_t i = 0; i < num; ++i) {
    out[i] = step == 0.0 ? (static_cast<double>(i) / div) * delta + start
                         : static_cast<double>(i) * step + start;
  }
  out[num - 1] = stop;
  return out;
}

std::vector<double> GetWindow(WindowType type, int n) {
  if (n <= 0) return {};
  if (type == WindowType::kOnes) return std::vector<double>(static_cast<size_t>(n), 1.0);
  // fftbins=True: a symmetric window of n + 1 points, last one dropped. scipy general_cosine
  // with a = [0.5, 0.5]: w = 0.5 * cos(0 * fac) + 0.5 * cos(1 * fac), fac = linspace(-pi, pi, M).
  const int64_t m = int64_t{n} + 1;
  if (n == 1) return {1.0};
  const std::vector<double> fac = Linspace(-std::numbers::pi, std::numbers::pi, m);
  std::vector<double> w(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    double v = 0.0;
    v += 0.5 * std::cos(0.0 * fac[i]);
    v += 0.5 * std::cos(1.0 * fac[i]);
    w[i] = v;
  }
  return w;
}

int64_t NumStftFrames(int64_t n, const StftOptions& o) {
  const int64_t padded = o.center ? n + 2 * (o.n_fft / 2) : n;
  if (padded < o.n_fft || o.hop_length <= 0) return 0;
  return 1 + (padded - o.n_fft) / o.hop_length;
}

std::vector<float> PadSignal(const float* y, int64_t n, const StftOptions& o) {
  if (!o.center) return std::vector<float>(y, y + n);
  const int64_t pad = o.n_fft / 2;
  std::vector<float> out;
  ReserveHuge(out, static_cast<size_t>(n + 2 * pad));
  out.resize(static_cast<size_t>(n + 2 * pad), 0.0f);
  std::copy(y, y + n, out.begin() + pad);
  if (o.pad_mode == PadMode::kConstant || n == 0) return out;
  if (n == 1) {  // numpy reflect of a single sample repeats it
    std::fill(out.begin(), out.end(), y[0]);
    return out;
  }
  // numpy 'reflect' (even-symmetric about the edge samples, edge not repeated) is periodic with
  // period 2(n-1); numpy's chunked padding of short signals gives the same values.
  const int64_t period = 2 * (n - 1);
  auto reflect = [&](int64_t i) {  // i: index into y, any integer
    int64_t m = i % period;
    if (m < 0) m += period;
    return m < n ? y[m] : y[period - m];
  };
  for (int64_t i = 0; i < pad; ++i) {
    out[i] = reflect(i - pad);
    out[pad + n + i] = reflect(n + i);
  }
  return out;
}

namespace {

Status CheckStftArgs(int64_t n, const StftOptions& o) {
  if (o.n_fft <= 0 || o.hop_length <= 0) {
    return InvalidArgumentError(
        "stft: n_fft and hop_length must be positive (n_fft=" + std::to_string(o.n_fft) +
        ", hop_length=" + std::to_string(o.hop_length) + ")");
  }
  if (n <= 0) return InvalidArgumentError("stft: empty signal");
  if (NumStftFrames(n, o) <= 0) {
    return InvalidArgumentError("stft: buffer is too short (n=" + std::to_string(n) +
                                ") for n_fft=" + std::to_string(o.n_fft));
  }
  return OkStatus();
}

// Sample p of PadSignal(y, n, o), computed on demand (the same values).
float PaddedAt(const float* y, int64_t n, const StftOptions& o, int64_t p) {
  if (!o.center) return y[p];
  const int64_t i = p - o.n_fft / 2;
  if (i >= 0 && i < n) return y[i];
  if (o.pad_mode == PadMode::kConstant || n == 0) return 0.0f;
  if (n == 1) return y[0];
  const int64_t period = 2 * (n - 1);
  int64_t m = i % period;
  if (m < 0) m += period;
  return m < n ? y[m] : y[period - m];
}

// The padded samples [p0, p0 + span) that frames are cut from: a pointer into y where they are
// all signal samples, else `scratch` filled from PaddedAt (the first and last frames only). The
// padded signal itself is never materialised.
const float* PaddedRange(const float* y, int64_t n, const StftOptions& o, int64_t p0, int64_t span,
                         std::vector<float>& scratch) {
  const int64_t i0 = p0 - (o.center ? o.n_fft / 2 : 0);
  if (i0 >= 0 && i0 + span <= n) return y + i0;
  scratch.resize(static_cast<size_t>(span));
  for (int64_t j = 0; j < span; ++j) scratch[j] = PaddedAt(y, n, o, p0 + j);
  return scratch.data();
}

// Frames t0 .. t0 + lanes - 1, multiplied by the float64 window, into RealFftBatch's lane layout
// (in[i * kLanes + l] = sample i of frame t0 + l); unused lanes are zero.
void LoadWindowedLanes(const float* y, int64_t n, const StftOptions& o,
                       const std::vector<double>& window, int64_t t0, int lanes,
                       std::vector<float>& scratch, double* in) {
  constexpr int kLanes = RealFftBatch::kLanes;
  const float* base =
      PaddedRange(y, n, o, t0 * o.hop_length,
                  static_cast<int64_t>(lanes - 1) * o.hop_length + o.n_fft, scratch);
  for (int i = 0; i < o.n_fft; ++i) {
    const double w = window[i];
    const float* src = base + i;
    double* row = in + static_cast<int64_t>(i) * kLanes;
    for (int l = 0; l < lanes; ++l) row[l] = w * static_cast<double>(src[l * o.hop_length]);
    for (int l = lanes; l < kLanes; ++l) row[l] = 0.0;
  }
}

// Calls fn(frame_index, const std::complex<double>* bins) for every frame.
template <typename Fn>
void ForEachFrame(const float* y, int64_t n, const StftOptions& o, Fn&& fn) {
  const std::vector<double> window = GetWindow(o.window, o.n_fft);
  const int64_t frames = NumStftFrames(n, o);
  std::vector<float> scratch;
  if (RealFftBatch::Supports(o.n_fft)) {
    constexpr int kLanes = RealFftBatch::kLanes;
    RealFftBatch fft(o.n_fft);
    const int nb = fft.num_bins();
    std::vector<std::complex<double>> bins(static_cast<size_t>(kLanes) * nb);
    double* in = fft.input();
    for (int64_t t0 = 0; t0 < frames; t0 += kLanes) {
      const int lanes = static_cast<int>(std::min<int64_t>(kLanes, frames - t0));
      LoadWindowedLanes(y, n, o, window, t0, lanes, scratch, in);
      fft.Forward(bins.data());
      for (int l = 0; l < lanes; ++l) fn(t0 + l, bins.data() + static_cast<int64_t>(l) * nb);
    }
    return;
  }
  RealFft fft(o.n_fft);
  std::vector<double> buf(static_cast<size_t>(o.n_fft));
  std::vector<std::complex<double>> bins(static_cast<size_t>(fft.num_bins()));
  for (int64_t t = 0; t < frames; ++t) {
    const float* frame = PaddedRange(y, n, o, t * o.hop_length, o.n_fft, scratch);
    for (int i = 0; i < o.n_fft; ++i) buf[i] = window[i] * static_cast<double>(frame[i]);
    fft.Forward(buf.data(), bins.data());
    fn(t, bins.data());
  }
}

}  // namespace

Status ForEachStftBlock(const float* y, int64_t n, const StftOptions& o, const StftBlockFn& fn) {
  LODGE_RETURN_IF_ERROR(CheckStftArgs(n, o));
  const int nb = o.n_fft / 2 + 1;
  std::vector<std::complex<float>> rows(static_cast<size_t>(kMagnitudeBlock) * nb);
  int64_t t0 = 0;
  int count = 0;
  ForEachFrame(y, n, o, [&](int64_t t, const std::complex<double>* bins) {
    if (count == 0) t0 = t;
    std::complex<float>* row = rows.data() + static_cast<int64_t>(count) * nb;
    for (int k = 0; k < nb; ++k) {
      row[k] = std::complex<float>(static_cast<float>(bins[k].real()),
                                   static_cast<float>(bins[k].imag()));
    }
    if (++count == kMagnitudeBlock) {
      fn(t0, count, rows.data());
      count = 0;
    }
  });
  if (count > 0) fn(t0, count, rows.data());
  return OkStatus();
}

StatusOr<ComplexMatrixRM> Stft(const float* y, int64_t n, const StftOptions& o) {
  LODGE_RETURN_IF_ERROR(CheckStftArgs(n, o));
  const int nb = o.n_fft / 2 + 1;
  ComplexMatrixRM out(NumStftFrames(n, o), nb);
  AdviseHugePages(out.data(), sizeof(std::complex<float>) * out.size());
  ForEachFrame(y, n, o, [&](int64_t t, const std::complex<double>* bins) {
    for (int k = 0; k < nb; ++k) {
      out(t, k) = std::complex<float>(static_cast<float>(bins[k].real()),
                                      static_cast<float>(bins[k].imag()));
    }
  });
  return out;
}

StatusOr<MatrixRM> PowerSpectrogram(const float* y, int64_t n, const StftOptions& o, int power) {
  if (power != 1 && power != 2) {
    return InvalidArgumentError("spectrogram: power must be 1 or 2, got " + std::to_string(power));
  }
  LODGE_RETURN_IF_ERROR(CheckStftArgs(n, o));
  const int nb = o.n_fft / 2 + 1;
  MatrixRM out(NumStftFrames(n, o), nb);
  AdviseHugePages(out.data(), sizeof(float) * out.size());
  LODGE_RETURN_IF_ERROR(
      ForEachMagnitudeBlock(y, n, o, [&](int, int64_t t0, int count, const float* lanes) {
        for (int l = 0; l < count; ++l) {
          float* dst = out.row(t0 + l).data();
          for (int k = 0; k < nb; ++k) {
            const float v = lanes[static_cast<int64_t>(k) * kMagnitudeBlock + l];
            dst[k] = power == 2 ? v * v : v;  // float32 square
          }
        }
      }));
  return out;
}

int MagnitudeWorkers(int64_t n, const StftOptions& o, int num_threads) {
  if (!RealFftBatch::Supports(o.n_fft)) return 1;
  const int64_t n_batches = (NumStftFrames(n, o) + kMagnitudeBlock - 1) / kMagnitudeBlock;
  return static_cast<int>(std::clamp<int64_t>(num_threads, 1, std::max<int64_t>(1, n_batches)));
}

Status ForEachMagnitudeBlock(const float* y, int64_t n, const StftOptions& o,
                             const MagnitudeBlockFn& fn, int num_threads) {
  LODGE_RETURN_IF_ERROR(CheckStftArgs(n, o));
  const int nb = o.n_fft / 2 + 1;
  const int64_t frames = NumStftFrames(n, o);
  if (!RealFftBatch::Supports(o.n_fft)) {
    std::vector<float> lanes(static_cast<size_t>(nb) * kMagnitudeBlock, 0.0f);
    ForEachFrame(y, n, o, [&](int64_t t, const std::complex<double>* bins) {
      for (int k = 0; k < nb; ++k) {
        const float re = static_cast<float>(bins[k].real());
        const float im = static_cast<float>(bins[k].imag());
        lanes[static_cast<size_t>(k) * kMagnitudeBlock] = std::hypot(re, im);  // np.abs(complex64)
      }
      fn(0, t, 1, lanes.data());
    });
    return OkStatus();
  }
  const std::vector<double> window = GetWindow(o.window, o.n_fft);
  constexpr int kLanes = RealFftBatch::kLanes;
  static_assert(kMagnitudeBlock == kLanes);
  const int64_t n_batches = (frames + kLanes - 1) / kLanes;
  auto run = [&](int worker, int64_t b0, int64_t b1) {
    RealFftBatch fft(o.n_fft);
    std::vector<float> lanes_buf(static_cast<size_t>(kLanes) * nb);
    std::vector<float> scratch;
    double* in = fft.input();
    for (int64_t b = b0; b < b1; ++b) {
      const int64_t t0 = b * kLanes;
      const int lanes = static_cast<int>(std::min<int64_t>(kLanes, frames - t0));
      LoadWindowedLanes(y, n, o, window, t0, lanes, scratch, in);
      fft.ForwardMagnitude(lanes_buf.data());
      fn(worker, t0, lanes, lanes_buf.data());
    }
  };
  ParallelRanges(n_batches, MagnitudeWorkers(n, o, num_threads), run);
  return OkStatus();
}

}  // namespace lodge::audio
