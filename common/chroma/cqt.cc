// librosa 0.7.2 cqt (the multirate recursion chroma_cens runs); see cqt.h.
#include "common/chroma/cqt.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "common/audio/fft.h"
#include "common/audio/resample.h"
#include "common/audio/stft.h"
#include "common/base/huge_pages.h"
#include "common/base/parallel_for.h"

namespace lodge::chroma {
namespace {

constexpr double kPi = 3.14159265358979323846;
// resampy 0.3.1 kaiser_fast rolloff (librosa audio.BW_FASTEST), used by cqt() to choose the
// resampler and the early-downsampling count.
constexpr double kBwFastest = 0.8682120388377784;

// cqt()/constant_q: Q = filter_scale / (2^(1/bpo) - 1), filter_scale 1.
double ConstantQ(int bpo) { return 1.0 / (std::pow(2.0, 1.0 / bpo) - 1.0); }

// filters.constant_q_lengths(sr, fmin, n_bins, bpo): Q * sr / (fmin * 2^(k / bpo)).
std::vector<double> ConstantQLengths(double sr, double fmin, int n_bins, int bpo) {
  const double q = ConstantQ(bpo);
  std::vector<double> lengths(n_bins);
  for (int k = 0; k < n_bins; ++k) {
    const double freq = fmin * std::pow(2.0, static_cast<double>(k) / bpo);
    lengths[k] = q * sr / freq;
  }
  return lengths;
}

int NumTwoFactors(int x) {
  if (x <= 0) return 0;
  int n = 0;
  while (x % 2 == 0) {
    ++n;
    x /= 2;
  }
  return n;
}

// util.sparsify_rows(x, quantile): drop, per row, the smallest magnitudes whose cumulative share
// of the row's L1 norm stays below `quantile`.
SparseRow SparsifyRow(const std::vector<std::complex<double>>& row, double quantile) {
  const size_t n = row.size();
  std::vector<double> mags(n);
  double norm = 0;
  for (size_t j = 0; j < n; ++j) {
    mags[j] = std::abs(row[j]);
    norm += mags[j];
  }
  std::vector<double> sorted = mags;
  std::sort(sorted.begin(), sorted.end());
  // threshold_idx = argmin(cumsum(sorted / norm) < quantile): the first index where the
  // cumulative share reaches the quantile (0 if it never does).
  size_t idx = 0;
  double cumulative = 0;
  for (size_t j = 0; j < n; ++j) {
    cumulative += sorted[j] / norm;
    if (!(cumulative < quantile)) {
      idx = j;
      break;
    }
  }
  const double threshold = sorted[idx];
  SparseRow out;
  for (size_t j = 0; j < n; ++j) {
    if (mags[j] >= threshold) {
      out.cols.push_back(static_cast<int>(j));
      out.values.push_back(row[j]);
    }
  }
  return out;
}

}  // namespace

double TunedFmin(double fmin, double tuning, int bins_per_octave) {
  return fmin * std::pow(2.0, tuning / bins_per_octave);
}

StatusOr<std::shared_ptr<const CqtFilterbank>> CqtFilterbank::Create(double sr, int hop,
                                                                     double fmin, int n_bins,
                                                                     int bpo) {
  if (!(sr > 0) || !std::isfinite(sr) || hop <= 0 || !(fmin > 0) || !std::isfinite(fmin) ||
      n_bins <= 0 || bpo <= 0) {
    return InvalidArgumentError("cqt: bad parameters (sr " + std::to_string(sr) + ", hop " +
                                std::to_string(hop) + ", fmin " + std::to_string(fmin) +
                                ", n_bins " + std::to_string(n_bins) + ", bins_per_octave " +
                                std::to_string(bpo) + ")");
  }
  auto fb = std::shared_ptr<CqtFilterbank>(new CqtFilterbank());
  fb->sr_ = sr;
  fb->hop_ = hop;
  fb->fmin_ = fmin;
  fb->n_bins_ = n_bins;
  fb->bpo_ = bpo;
  fb->n_octaves_ = (n_bins + bpo - 1) / bpo;
  const int n_filters = std::min(bpo, n_bins);
  const double q = ConstantQ(bpo);

  // The top octave: cqt_frequencies(n_bins, fmin)[-bpo:].
  const double fmin_t = fmin * std::pow(2.0, static_cast<double>(n_bins - n_filters) / bpo);
  const double fmax_t = fmin * std::pow(2.0, static_cast<double>(n_bins - 1) / bpo);
  const double nyquist = sr / 2.0;
  const double filter_cutoff = fmax_t * (1.0 + 0.5 * kHannBandwidth / q);
  if (filter_cutoff > nyquist) {
    return InvalidArgumentError("cqt: filter pass-band " + std::to_string(filter_cutoff) +
                                " Hz lies beyond Nyquist " + std::to_string(nyquist) + " Hz");
  }
  if (!(filter_cutoff < kBwFastest * nyquist)) {
    return UnimplementedError("cqt: top octave needs librosa's kaiser_best stage (sr " +
                              std::to_string(sr) +
                              "); only the kaiser_fast recursion is "
                              "implemented");
  }
  const int num_twos = NumTwoFactors(hop);
  const int early1 = std::max(
      0, static_cast<int>(std::ceil(std::log2(kBwFastest * nyquist / filter_cutoff))) - 1 - 1);
  const int early2 = std::max(0, num_twos - fb->n_octaves_ + 1);
  if (std::min(early1, early2) > 0) {
    return UnimplementedError("cqt: librosa would downsample early by 2^" +
                              std::to_string(std::min(early1, early2)) + " at sr " +
                              std::to_string(sr) + "; not implemented");
  }
  if (num_twos < fb->n_octaves_ - 1) {
    return InvalidArgumentError("cqt: hop_length " + std::to_string(hop) +
                                " must be a multiple of 2^" + std::to_string(fb->n_octaves_ - 1) +
                                " for a " + std::to_string(fb->n_octaves_) + "-octave CQT");
  }

  // filters.constant_q(sr, fmin_t, n_filters, bpo, norm=1, pad_fft=True), complex64.
  const std::vector<double> lengths_t = ConstantQLengths(sr, fmin_t, n_filters, bpo);
  const double max_len = *std::max_element(lengths_t.begin(), lengths_t.end());
  const int n_fft = static_cast<int>(std::pow(2.0, std::ceil(std::log2(max_len))));
  fb->n_fft_ = n_fft;
  const int n_half = n_fft / 2 + 1;
  const double inv_sr = 1.0 / sr;  // numpy complex / real: multiply by the reciprocal
  audio::ComplexFft fft(n_fft);
  std::vector<std::complex<double>> padded(n_fft);
  std::vector<std::complex<double>> spectrum(n_fft);
  std::vector<SparseRow> top(n_filters);
  for (int k = 0; k < n_filters; ++k) {
    const double len = lengths_t[k];
    const double freq = q * sr / len;  // constant_q recomputes freq from the length
    const double start = std::floor(-len / 2.0);
    const double stop = std::floor(len / 2.0);
    const int m = static_cast<int>(stop - start);
    const std::vector<double> window = audio::GetWindow(audio::WindowType::kHann, m);
    std::vector<std::complex<double>> sig(m);
    double l1 = 0;
    for (int j = 0; j < m; ++j) {
      const double theta = (start + j) * 2.0 * kPi * freq * inv_sr;
      sig[j] = std::complex<double>(std::cos(theta) * window[j], std::sin(theta) * window[j]);
      l1 += std::abs(sig[j]);
    }
    // util.normalize(norm=1), then np.asarray(dtype=complex64), pad_center, then
    // `basis *= lengths / n_fft` in place (complex64).
    const double inv_l1 = 1.0 / l1;
    const double scale = len / static_cast<double>(n_fft);
    std::fill(padded.begin(), padded.end(), std::complex<double>(0, 0));
    const int lpad = (n_fft - m) / 2;
    for (int j = 0; j < m; ++j) {
      const float re = static_cast<float>(sig[j].real() * inv_l1);
      const float im = static_cast<float>(sig[j].imag() * inv_l1);
      padded[lpad + j] =
          std::complex<double>(static_cast<float>(re * scale), static_cast<float>(im * scale));
    }
    fft.Forward(padded.data(), spectrum.data());
    spectrum.resize(n_half);
    top[k] = SparsifyRow(spectrum, kCqtSparsity);
    spectrum.resize(n_fft);
  }
  fb->bases_.push_back(std::move(top));
  // 0.7.2: `fft_basis[:] *= np.sqrt(2)` before each lower octave.
  const double sqrt2 = std::sqrt(2.0);
  for (int i = 1; i < fb->n_octaves_; ++i) {
    std::vector<SparseRow> next = fb->bases_.back();
    for (SparseRow& row : next) {
      for (auto& v : row.values) v = std::complex<double>(v.real() * sqrt2, v.imag() * sqrt2);
    }
    fb->bases_.push_back(std::move(next));
  }
  fb->lengths_ = ConstantQLengths(sr, fmin, n_bins, bpo);
  return std::shared_ptr<const CqtFilterbank>(std::move(fb));
}

OctaveDecimator KaiserFastOctaveDecimator(int num_threads) {
  return [num_threads](std::span<const float> y) {
    audio::ResampleOptions o;
    o.filter = audio::ResampleFilter::kKaiserFast;
    o.num_threads = num_threads;
    return audio::LibrosaResample(y.data(), static_cast<int64_t>(y.size()), 2.0, 1.0,
                                  /*scale=*/true, o);
  };
}

namespace {

audio::StftOptions OctaveStftOptions(const CqtFilterbank& fb, int octave) {
  audio::StftOptions options;
  options.n_fft = fb.n_fft();
  options.hop_length = fb.hop() >> octave;
  options.window = audio::WindowType::kOnes;
  options.pad_mode = audio::PadMode::kReflect;
  return options;
}

// One basis row times an STFT frame, in complex double, each product written out:
// (ac - bd, ad + bc) is exactly what libgcc's __muldc3 returns for finite operands (it only adds
// NaN recovery), without the call per product.
std::complex<double> SparseDot(const SparseRow& row, const std::complex<float>* frame) {
  double acc_re = 0, acc_im = 0;
  for (size_t j = 0; j < row.cols.size(); ++j) {
    const std::complex<float> x = frame[row.cols[j]];
    const double vr = row.values[j].real(), vi = row.values[j].imag();
    const double xr = x.real(), xi = x.imag();
    acc_re += vr * xr - vi * xi;
    acc_im += vr * xi + vi * xr;
  }
  return {acc_re, acc_im};
}

}  // namespace

Status OctaveResponse(const CqtFilterbank& fb, int octave, std::span<const float> y_oct,
                      ComplexMatrixD* out) {
  const audio::StftOptions options = OctaveStftOptions(fb, octave);
  StatusOr<audio::ComplexMatrixRM> d =
      audio::Stft(y_oct.data(), static_cast<int64_t>(y_oct.size()), options);
  if (!d.ok()) return d.status().WithContext("cqt octave " + std::to_string(octave));
  const auto n_frames = static_cast<int64_t>(d->rows());
  const std::vector<SparseRow>& basis = fb.basis(octave);
  out->resize(static_cast<int64_t>(basis.size()), n_frames);
  for (int64_t t = 0; t < n_frames; ++t) {
    const std::complex<float>* frame = d->row(t).data();
    for (size_t r = 0; r < basis.size(); ++r)
      (*out)(static_cast<int64_t>(r), t) = SparseDot(basis[r], frame);
  }
  return OkStatus();
}

namespace {

// Signal lengths of the octaves: librosa's fix_length to ceil(n / 2) per halving.
std::vector<int64_t> OctaveLengths(const CqtFilterbank& fb, int64_t n) {
  std::vector<int64_t> lens(static_cast<size_t>(fb.n_octaves()));
  lens[0] = n;
  for (size_t i = 1; i < lens.size(); ++i)
    lens[i] = audio::LibrosaResampledLength(lens[i - 1], 2.0, 1.0);
  return lens;
}

// |response| of one octave's rows, scaled as CqtMagnitude does, into mag's rows of that octave
// for frames t < mag.cols().
Status OctaveMagnitude(const CqtFilterbank& fb, int octave, std::span<const float> y_oct,
                       Eigen::Ref<MatrixRMd> mag) {
  const audio::StftOptions options = OctaveStftOptions(fb, octave);
  const std::vector<SparseRow>& basis = fb.basis(octave);
  const int n_oct = fb.n_octaves(), bpo = fb.bins_per_octave();
  const int skip = n_oct * bpo - fb.n_bins();
  const int nb = options.n_fft / 2 + 1;
  const int64_t n_frames = mag.cols();
  std::vector<int> bin(basis.size());
  std::vector<double> inv(basis.size());
  for (size_t r = 0; r < basis.size(); ++r) {
    bin[r] = (n_oct - 1 - octave) * bpo + static_cast<int>(r) - skip;  // < 0: trimmed away
    inv[r] = bin[r] >= 0 ? 1.0 / std::sqrt(fb.lengths()[bin[r]]) : 0.0;
  }
  const Status st = audio::ForEachStftBlock(
      y_oct.data(), static_cast<int64_t>(y_oct.size()), options,
      [&](int64_t t0, int count, const std::complex<float>* rows) {
        for (int f = 0; f < count && t0 + f < n_frames; ++f) {
          const std::complex<float>* frame = rows + static_cast<int64_t>(f) * nb;
          for (size_t r = 0; r < basis.size(); ++r) {
            if (bin[r] < 0) continue;
            // As OctaveResponse, then CqtMagnitude's scale and magnitude.
            const std::complex<double> acc = SparseDot(basis[r], frame);
            mag(bin[r], t0 + f) =
                std::abs(std::complex<double>(acc.real() * inv[r], acc.imag() * inv[r]));
          }
        }
      });
  if (!st.ok()) return st.WithContext("cqt octave " + std::to_string(octave));
  return OkStatus();
}

}  // namespace

int64_t CqtFrames(const CqtFilterbank& fb, int64_t n) {
  const std::vector<int64_t> lens = OctaveLengths(fb, n);
  int64_t frames = INT64_MAX;
  for (int i = 0; i < fb.n_octaves(); ++i) {
    frames = std::min(frames, audio::NumStftFrames(lens[i], OctaveStftOptions(fb, i)));
  }
  return frames;
}

Status CqtMagnitudeInto(const CqtFilterbank& fb, std::span<const float> y, int num_threads,
                        Eigen::Ref<MatrixRMd> mag) {
  if (y.empty()) return InvalidArgumentError("cqt: empty signal");
  for (size_t i = 0; i < y.size(); ++i) {
    if (!std::isfinite(y[i])) {
      return InvalidArgumentError("cqt: sample " + std::to_string(i) + " is not finite");
    }
  }
  const int n_oct = fb.n_octaves();
  const std::vector<int64_t> lens = OctaveLengths(fb, static_cast<int64_t>(y.size()));
  std::vector<int64_t> offset(static_cast<size_t>(n_oct), 0);
  for (int i = 2; i < n_oct; ++i) offset[i] = offset[i - 1] + lens[i - 1];
  HugeBuffer<float> lower(static_cast<size_t>(n_oct > 1 ? offset[n_oct - 1] + lens[n_oct - 1] : 0));
  auto signal = [&](int i) -> std::span<const float> {
    return i == 0 ? y
                  : std::span<const float>(lower.data() + offset[i], static_cast<size_t>(lens[i]));
  };
  audio::ResampleOptions ro;
  ro.filter = audio::ResampleFilter::kKaiserFast;
  ro.num_threads = num_threads;
  for (int i = 1; i < n_oct; ++i) {
    if (lens[i - 1] < 2) {
      return InvalidArgumentError("cqt: input signal of " + std::to_string(y.size()) +
                                  " samples is too short for a " + std::to_string(n_oct) +
                                  "-octave CQT");
    }
    // resample(y, 2, 1, res_type='kaiser_fast', scale=True): KaiserFastOctaveDecimator's values.
    const std::span<const float> src = signal(i - 1);
    const Status st = audio::LibrosaResampleInto(src.data(), static_cast<int64_t>(src.size()), 2.0,
                                                 1.0, /*scale=*/true, ro, lower.data() + offset[i]);
    if (!st.ok()) return st.WithContext("cqt octave " + std::to_string(i));
  }
  if (mag.rows() != fb.n_bins() || mag.cols() != CqtFrames(fb, static_cast<int64_t>(y.size()))) {
    return InvalidArgumentError("cqt: output is " + std::to_string(mag.rows()) + "x" +
                                std::to_string(mag.cols()) + ", expected " +
                                std::to_string(fb.n_bins()) + "x" +
                                std::to_string(CqtFrames(fb, static_cast<int64_t>(y.size()))));
  }
  return ParallelFor(n_oct, std::max(1, num_threads),
                     [&](int i, int /*worker*/) { return OctaveMagnitude(fb, i, signal(i), mag); });
}

StatusOr<MatrixRMd> CqtMagnitude(const CqtFilterbank& fb, std::span<const float> y,
                                 const OctaveDecimator& decimate, int num_threads) {
  if (y.empty()) return InvalidArgumentError("cqt: empty signal");
  for (size_t i = 0; i < y.size(); ++i) {
    if (!std::isfinite(y[i])) {
      return InvalidArgumentError("cqt: sample " + std::to_string(i) + " is not finite");
    }
  }
  const int n_oct = fb.n_octaves();
  const int bpo = fb.bins_per_octave();
  // The octave signals (a sequential chain of halvings), then the octaves' responses, which are
  // independent: split over the threads (octave i's result does not depend on which thread).
  std::vector<std::vector<float>> lower(static_cast<size_t>(std::max(0, n_oct - 1)));
  auto signal = [&](int i) -> std::span<const float> {
    return i == 0 ? y : std::span<const float>(lower[i - 1]);
  };
  for (int i = 1; i < n_oct; ++i) {
    const std::span<const float> current = signal(i - 1);
    if (current.size() < 2) {
      return InvalidArgumentError("cqt: input signal of " + std::to_string(y.size()) +
                                  " samples is too short for a " + std::to_string(n_oct) +
                                  "-octave CQT");
    }
    StatusOr<std::vector<float>> next = decimate(current);
    if (!next.ok()) return next.status().WithContext("cqt octave " + std::to_string(i));
    lower[i - 1] = std::move(*next);
  }
  std::vector<ComplexMatrixD> responses(n_oct);
  LODGE_RETURN_IF_ERROR(ParallelFor(n_oct, std::max(1, num_threads), [&](int i, int /*worker*/) {
    return OctaveResponse(fb, i, signal(i), &responses[i]);
  }));
  int64_t n_frames = responses[0].cols();
  for (const auto& r : responses) n_frames = std::min<int64_t>(n_frames, r.cols());

  // __trim_stack: octaves low -> high, keep the last n_bins rows; then C /= sqrt(lengths).
  const int n_bins = fb.n_bins();
  const int skip = n_oct * bpo - n_bins;
  MatrixRMd mag(n_bins, n_frames);
  for (int b = 0; b < n_bins; ++b) {
    const int s = b + skip;
    const int octave = n_oct - 1 - s / bpo;
    const int r = s % bpo;
    const double inv = 1.0 / std::sqrt(fb.lengths()[b]);
    for (int64_t t = 0; t < n_frames; ++t) {
      const std::complex<double> z = responses[octave](r, t);
      mag(b, t) = std::abs(std::complex<double>(z.real() * inv, z.imag() * inv));
    }
  }
  return mag;
}

}  // namespace lodge::chroma
