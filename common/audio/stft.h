// Short-time Fourier transform as librosa 0.7.2 `core.stft` computes it, and windows.
//
// Frames: with center=true the signal is padded by n_fft/2 on both sides (pad_mode reflect =
// numpy 'reflect', mirror without repeating the edge sample, applied repeatedly for signals
// shorter than the pad; constant = zeros, librosa >= 0.9), then framed with `hop_length`:
// n_frames = 1 + (n + 2*(n_fft/2) - n_fft) / hop; frame t covers padded samples
// [t*hop, t*hop + n_fft), i.e. is centred on input sample t*hop.
// Each frame is multiplied by the float64 window and transformed in float64 (RealFftBatch, 8
// frames at a time, for power-of-two n_fft; RealFft otherwise); the result is stored as
// complex64, like librosa's `dtype=np.complex64` STFT matrix. Frames are read from the signal
// itself; padded samples are computed (PadSignal's values) only for the frames that reach past
// an end, so no padded copy is made.
//
// Layout: **frame-major** (n_frames, n_fft/2 + 1) row-major — row t is frame t (the transpose
// of librosa's (bins, frames)).
//
// The FFTs are in fft.h; only the librosa framing/padding/windowing is written here.
// Thread safety: reentrant (per-call FFT plan and buffers).
#ifndef LODGE_COMMON_AUDIO_STFT_H_
#define LODGE_COMMON_AUDIO_STFT_H_

#include <Eigen/Core>
#include <complex>
#include <cstdint>
#include <functional>
#include <vector>

#include "common/base/status.h"
#include "common/base/tensor.h"

namespace lodge::audio {

using ComplexMatrixRM =
    Eigen::Matrix<std::complex<float>, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

enum class WindowType {
  kHann,  // periodic Hann, scipy get_window('hann', n, fftbins=True)
  kOnes,  // rectangular (librosa CQT octaves: window='ones')
};
enum class PadMode { kReflect, kConstant };

// scipy.signal.get_window(type, n, fftbins=True) in float64 (Hann: 0.5 + 0.5 cos(linspace(-pi,
// pi, n + 1))[:n], scipy's general_cosine form).
std::vector<double> GetWindow(WindowType type, int n);

// numpy.linspace(start, stop, num) (endpoint=True), with numpy's rounding: start + i*step, last
// element = stop exactly.
std::vector<double> Linspace(double start, double stop, int64_t num);

struct StftOptions {
  int n_fft = 2048;                       // librosa default
  int hop_length = 512;                   // librosa default n_fft / 4
  WindowType window = WindowType::kHann;  // librosa default 'hann'
  bool center = true;                     // librosa default
  PadMode pad_mode = PadMode::kReflect;   // librosa 0.7.2 default 'reflect'
};

// 1 + (n_padded - n_fft) / hop, or 0 if the (padded) signal is shorter than n_fft.
int64_t NumStftFrames(int64_t n, const StftOptions& options);

// The padded signal the frames are cut from (float32, as np.pad of the float32 signal).
std::vector<float> PadSignal(const float* y, int64_t n, const StftOptions& options);

// Complex STFT (n_frames, n_fft/2 + 1), complex64. InvalidArgument if n_fft/hop are not positive,
// the signal is empty or shorter than n_fft after padding (librosa: "Buffer is too short").
StatusOr<ComplexMatrixRM> Stft(const float* y, int64_t n, const StftOptions& options = {});

// librosa `_spectrogram`: np.abs(stft) ** power in float32, (n_frames, n_fft/2 + 1). power 1
// or 2 (|X| is the float32 hypot of the complex64 value, then squared in float32).
StatusOr<MatrixRM> PowerSpectrogram(const float* y, int64_t n, const StftOptions& options = {},
                                    int power = 2);

// |STFT| (PowerSpectrogram power 1, the same values) without materialising it: calls
// fn(worker, t0, count, lanes) for consecutive blocks of up to kMagnitudeBlock frames, in lane
// layout: lanes[k * kMagnitudeBlock + l] = bin k of frame t0 + l (l < count; the other lanes
// hold no frame), (n_fft/2 + 1) * kMagnitudeBlock float32, valid during the call. The frames are
// split into num_threads contiguous ranges (worker w has the w-th; workers > 0 run on threads
// of their own, concurrently), each delivered in frame order; fn must be safe to call from
// several threads for different workers. A frame's values never depend on the split.
// Same errors as Stft.
inline constexpr int kMagnitudeBlock = 8;
using MagnitudeBlockFn = std::function<void(int worker, int64_t t0, int count, const float* lanes)>;
Status ForEachMagnitudeBlock(const float* y, int64_t n, const StftOptions& options,
                             const MagnitudeBlockFn& fn, int num_threads = 1);
// The complex STFT (Stft's complex64 values) without materialising it: fn(t0, count, rows)
// for consecutive blocks of up to kMagnitudeBlock frames in frame order, rows = count x
// (n_fft/2 + 1) complex64, valid during the call. Same errors as Stft.
using StftBlockFn = std::function<void(int64_t t0, int count, const std::complex<float>* rows)>;
Status ForEachStftBlock(const float* y, int64_t n, const StftOptions& options,
                        const StftBlockFn& fn);

// The number of workers ForEachMagnitudeBlock uses for `num_threads` (at most one per block).
int MagnitudeWorkers(int64_t n, const StftOptions& options, int num_threads);

}  // namespace lodge::audio

#endif  // LODGE_COMMON_AUDIO_STFT_H_
