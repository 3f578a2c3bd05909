#include "common/audio/resample.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>
#include <numeric>
#include <string>
#include <utility>

#include "common/base/huge_pages.h"
#include "common/base/parallel_for.h"
#include "common/base/simd.h"

namespace lodge::audio {
namespace {

// Cephes i0 Chebyshev coefficients (numpy.lib.function_base _i0A/_i0B; scipy.special.i0 uses the
// same Cephes code). I0(x) = exp(x) * chbevl(x/2 - 2, A) for x <= 8, else
// exp(x) * chbevl(32/x - 2, B) / sqrt(x).
constexpr double kI0A[] = {
    -4.41534164647933937950E-18, 3.33079451882223809783E-17,  -2.43127984654795469359E-16,
    1.71539128555513303061E-15,  -1.16853328779934516808E-14, 7.67618549860493561688E-14,
    -4.85644678311192946090E-13, 2.95505266312963983461E-12,  -1.72682629144155570723E-11,
    9.67580903537323691224E-11,  -5.18979560163526290666E-10, 2.65982372468238665035E-9,
    -1.30002500998624804212E-8,  6.04699502254191894932E-8,   -2.67079385394061173391E-7,
    1.11738753912010371815E-6,   -4.41673835845875056359E-6,  1.64484480707288970893E-5,
    -5.75419501008210370398E-5,  1.88502885095841655729E-4,   -5.76375574538582365885E-4,
    1.63947561694133579842E-3,   -4.32430999505057594430E-3,  1.05464603945949983183E-2,
    -2.37374148058994688156E-2,  4.93052842396707084878E-2,   -9.49010970480476444210E-2,
    1.71620901522208775349E-1,   -3.04682672343198398683E-1,  6.76795274409476084995E-1};
constexpr double kI0B[] = {
    -7.23318048787475395456E-18, -4.83050448594418207126E-18, 4.46562142029675999901E-17,
    3.46122286769746109310E-17,  -2.82762398051658348494E-16, -3.42548561967721913462E-16,
    1.77256013305652638360E-15,  3.81168066935262242075E-15,  -9.55484669882830764870E-15,
    -4.15056934728722208663E-14, 1.54008621752140982691E-14,  3.85277838274214270114E-13,
    7.18012445138366623367E-13,  -1.79417853150680611778E-12, -1.32158118404477131188E-11,
    -3.14991652796324136454E-11, 1.18891471078464383424E-11,  4.94060238822496958910E-10,
    3.39623202570838634515E-9,   2.26666899049817806459E-8,   2.04891858946906374183E-7,
    2.89137052083475648297E-6,   6.88975834691682398426E-5,   3.36911647825569408990E-3,
    8.04490411014108831608E-1};

template <size_t N>
double Chbevl(double x, const double (&c)[N]) {
  double b0 = c[0], b1 = 0, b2 = 0;
  for (size_t i = 1; i < N; ++i) {
    b2 = b1;
    b1 = b0;
    b0 = x * b1 - b2 + c[i];
  }
  return 0.5 * (b0 - b2);
}

double BesselI0(double x) {
  x = std::fabs(x);
  if (x <= 8.0) return std::exp(x) * Chbevl(x / 2.0 - 2.0, kI0A);
  return std::exp(x) * Chbevl(32.0 / x - 2.0, kI0B) / std::sqrt(x);
}

// resampy 0.3.1 filter parameters (see the header for their source).
struct FilterParams {
  int num_zeros;
  int precision_bits;
  double rolloff;
  double beta;
};
constexpr FilterParams kKaiserBestParams = {50, 13, 0.9173473712608761, 12.984585247040014};
constexpr FilterParams kKaiserFastParams = {24, 9, 0.8682120388377784, 9.903224416455277};

SincFilter BuildSincFilter(const FilterParams& p) {
  SincFilter f;
  f.num_zeros = p.num_zeros;
  f.samples_per_crossing = 1 << p.precision_bits;
  f.rolloff = p.rolloff;
  f.beta = p.beta;
  const int64_t n = int64_t{f.num_zeros} * f.samples_per_crossing;
  // taper = kaiser(2n + 1, beta)[n:] (only that half is evaluated: the same expression as
  // KaiserWindow's for those indices); sinc_win = r * sinc(r * linspace(0, num_zeros, n + 1)).
  const double alpha = static_cast<double>(2 * n) / 2.0;
  const double denom = BesselI0(p.beta);
  auto kaiser_at = [&](int64_t i) {
    const double r = (static_cast<double>(i) - alpha) / alpha;
    return BesselI0(p.beta * std::sqrt(1.0 - r * r)) / denom;
  };
  ReserveHuge(f.half_window, static_cast<size_t>(n + 1));
  f.half_window.resize(static_cast<size_t>(n + 1));
  const double step = static_cast<double>(f.num_zeros) / static_cast<double>(n);  // exact: 2^-bits
  for (int64_t k = 0; k <= n; ++k) {
    const double x = p.rolloff * (k == n ? static_cast<double>(f.num_zeros) : k * step);
    const double px = std::numbers::pi * (x == 0.0 ? 1.0e-20 : x);  // np.sinc
    const double sinc_win = p.rolloff * (std::sin(px) / px);
    f.half_window[static_cast<size_t>(k)] = kaiser_at(n + k) * sinc_win;
  }
  return f;
}

// The resampy kernel state shared by all outputs of one call.
struct Kernel {
  const float* x;
  int64_t n_orig;
  const double* wd;  // interleaved (interp_win[k], interp_delta[k])
  int64_t nwin;
  int64_t index_step;
  double scale;  // float32-rounded min(1, ratio)
  double num_table;
};

// Per-output positions: input index n, left/right table offsets, interpolation factors and
// tap counts, exactly as resampy's resample_f derives them from the time register.
struct Taps {
  int64_t n;
  int64_t off_l, off_r;
  double eta_l, eta_r;
  int64_t count_l, count_r;
};

inline Taps TapsAt(const Kernel& k, double time_register) {
  Taps t;
  t.n = static_cast<int64_t>(time_register);
  double frac = k.scale * (time_register - static_cast<double>(t.n));
  double index_frac = frac * k.num_table;
  t.off_l = static_cast<int64_t>(index_frac);
  t.eta_l = index_frac - static_cast<double>(t.off_l);
  t.count_l = std::min(t.n + 1, (k.nwin - t.off_l) / k.index_step);
  frac = k.scale - frac;
  index_frac = frac * k.num_table;
  t.off_r = static_cast<int64_t>(index_frac);
  t.eta_r = index_frac - static_cast<double>(t.off_r);
  t.count_r = std::max<int64_t>(0, std::min(k.n_orig - t.n - 1, (k.nwin - t.off_r) / k.index_step));
  return t;
}

// One tap: y = float32(y + (win + eta * delta) * x), in float64 as numba evaluates it.
inline float Tap(float acc, const double* wd, int64_t idx, double eta, float x) {
  const double weight = wd[2 * idx] + eta * wd[2 * idx + 1];
  return static_cast<float>(static_cast<double>(acc) + weight * static_cast<double>(x));
}

constexpr int kLanes = 8;

// Outputs [t0, t1) with time registers tr[t - t0]; lanes of kLanes outputs run in lockstep over
// their common tap count, then each finishes alone (per-output tap order unchanged).
void RunKernel(const Kernel& k, const double* tr, int64_t t0, int64_t t1, float* y) {
  const double* wd = k.wd;
  const float* x = k.x;
  const int64_t st = k.index_step;
  int64_t t = t0;
  for (; t + kLanes <= t1; t += kLanes) {
    Taps p[kLanes];
    float acc[kLanes];
    int64_t common_l = INT64_MAX, common_r = INT64_MAX;
    for (int l = 0; l < kLanes; ++l) {
      p[l] = TapsAt(k, tr[t - t0 + l]);
      acc[l] = 0.0f;
      common_l = std::min(common_l, p[l].count_l);
      common_r = std::min(common_r, p[l].count_r);
    }
    for (int64_t i = 0; i < common_l; ++i) {
      for (int l = 0; l < kLanes; ++l) {
        acc[l] = Tap(acc[l], wd, p[l].off_l + i * st, p[l].eta_l, x[p[l].n - i]);
      }
    }
    for (int l = 0; l < kLanes; ++l) {
      for (int64_t i = common_l; i < p[l].count_l; ++i) {
        acc[l] = Tap(acc[l], wd, p[l].off_l + i * st, p[l].eta_l, x[p[l].n - i]);
      }
    }
    for (int64_t i = 0; i < common_r; ++i) {
      for (int l = 0; l < kLanes; ++l) {
        acc[l] = Tap(acc[l], wd, p[l].off_r + i * st, p[l].eta_r, x[p[l].n + i + 1]);
      }
    }
    for (int l = 0; l < kLanes; ++l) {
      for (int64_t i = common_r; i < p[l].count_r; ++i) {
        acc[l] = Tap(acc[l], wd, p[l].off_r + i * st, p[l].eta_r, x[p[l].n + i + 1]);
      }
      y[t + l] = acc[l];
    }
  }
  for (; t < t1; ++t) {
    const Taps p = TapsAt(k, tr[t - t0]);
    float acc = 0.0f;
    for (int64_t i = 0; i < p.count_l; ++i)
      acc = Tap(acc, wd, p.off_l + i * st, p.eta_l, x[p.n - i]);
    for (int64_t i = 0; i < p.count_r; ++i) {
      acc = Tap(acc, wd, p.off_r + i * st, p.eta_r, x[p.n + i + 1]);
    }
    y[t] = acc;
  }
}

// ---- Phase-locked lanes ----------------------------------------------------------------------
// For a rational ratio p/q (integer rates), outputs t and t + S (S a multiple of p) sit at the
// same fractional input position, S*q/p inputs apart. A super-block runs 8 lanes, lane l taking
// outputs base + l*S + j, j = 0..S-1. When all 8 lanes of a step j have the same table offsets,
// tap counts and relative input index (the float64 time registers agree to far below a table
// step almost always), they share the table entries (broadcast) and read their inputs from a
// lane-interleaved copy of x (one 8-float load per tap); each lane keeps its own eta and its own
// float32 accumulator, so every output is computed with exactly the scalar kernel's operations.
// Steps where the lanes disagree (time-register rounding at a table-entry boundary, signal
// edges) run the scalar kernel per lane.
typedef double V8d __attribute__((vector_size(64)));
typedef float V8f __attribute__((vector_size(32)));

struct PhaseLock {
  int64_t span = 0;     // S: outputs per lane in a super-block (multiple of p)
  int64_t in_step = 0;  // S * q / p: input offset between lanes
};

void RunOne(const Kernel& k, double time_register, float* out) {
  const Taps p = TapsAt(k, time_register);
  const int64_t st = k.index_step;
  float acc = 0.0f;
  for (int64_t i = 0; i < p.count_l; ++i)
    acc = Tap(acc, k.wd, p.off_l + i * st, p.eta_l, k.x[p.n - i]);
  for (int64_t i = 0; i < p.count_r; ++i)
    acc = Tap(acc, k.wd, p.off_r + i * st, p.eta_r, k.x[p.n + i + 1]);
  *out = acc;
}

// S for integer rates with a small enough period p; span 0 = not applicable.
PhaseLock PlanPhaseLock(double sr_orig, double sr_new, int64_t n_out) {
  PhaseLock lock;
  if (sr_orig != std::floor(sr_orig) || sr_new != std::floor(sr_new) || sr_orig > 1e9 ||
      sr_new > 1e9) {
    return lock;
  }
  const int64_t a = static_cast<int64_t>(sr_new), b = static_cast<int64_t>(sr_orig);
  const int64_t g = std::gcd(a, b);
  const int64_t p = a / g, q = b / g;
  constexpr int64_t kMinSpan = 2048;  // outputs per lane: amortises the interleaved copy
  const int64_t span = p * ((kMinSpan + p - 1) / p);
  if (span > 65536 || span * kLanes > n_out) return lock;
  lock.span = span;
  lock.in_step = span / p * q;
  return lock;
}

// ---- Exact phases ------------------------------------------------------------------------------
// When resampy's time increment 1 / (sr_new / sr_orig), as float64, equals q / p exactly with p a
// power of two (p/q the reduced rate ratio; 44100 -> 15360: 256/735, 44100 -> 22050: 1/2), every
// partial sum of the time register is exactly representable, so the register of output t is
// exactly t q / p: its table offsets, interpolation factors and (interior) tap counts depend only
// on the phase t mod p, and its input index is n0[t mod p] + (t / p) q. The float64 tap weights
// win + eta * delta are then computed once per phase (the same operations as Tap(), so the same
// values) and every interior output is a plain dot product in resampy's tap order with float32
// rounding after every tap. Lanes are the phase-locked super-block layout above (8 outputs of the
// same phase, one lane-interleaved float64 copy of the input), kExactChains steps interleaved.
// Outputs whose taps reach a signal edge use the scalar kernel.
struct PhaseTable {
  int64_t p = 0, q = 0;
  int64_t max_l = 0, max_r = 0;           // most taps of any phase, per wing
  std::vector<int64_t> n0;                // floor(ph q / p)
  std::vector<int32_t> count_l, count_r;  // interior tap counts of each phase
  std::vector<double> wl, wr;             // [ph * max_l + i], [ph * max_r + i]
};

constexpr int64_t kExactMaxPeriod = 4096;  // bounds the per-request weight table (p * taps)
constexpr int64_t kExactMinSpan = 512;     // outputs per lane in a super-block

// p, q if the time register is exact (see above); p = 0 otherwise.
std::pair<int64_t, int64_t> ExactPeriod(double sr_orig, double sr_new, double time_increment,
                                        int64_t n_out) {
  if (sr_orig != std::floor(sr_orig) || sr_new != std::floor(sr_new) || sr_orig > 1e9 ||
      sr_new > 1e9) {
    return {0, 0};
  }
  const int64_t a = static_cast<int64_t>(sr_new), b = static_cast<int64_t>(sr_orig);
  const int64_t g = std::gcd(a, b);
  const int64_t p = a / g, q = b / g;
  if ((p & (p - 1)) != 0 || p > kExactMaxPeriod) return {0, 0};
  if (static_cast<double>(q) / static_cast<double>(p) != time_increment) return {0, 0};
  if (static_cast<double>(n_out + 1) * static_cast<double>(q) >= 0x1p52) return {0, 0};
  return {p, q};
}

// The time register of output t when ExactPeriod holds: equal to resampy's running sum.
inline double ExactRegister(int64_t t, int64_t p, int64_t q) {
  return static_cast<double>(t * q) / static_cast<double>(p);
}

// win[i] / delta[i] of resampy's interp_win / interp_delta, computed from the half window as
// ResampyResample's table holds them (the same float64 operations, so the same values).
struct WindowAt {
  const std::vector<double>& h;
  double ratio;
  bool down;
  double Win(int64_t i) const { return down ? h[i] * ratio : h[i]; }
  double Delta(int64_t i) const {
    return i + 1 < static_cast<int64_t>(h.size()) ? Win(i + 1) - Win(i) : 0.0;
  }
};

PhaseTable BuildPhaseTable(const Kernel& k, const WindowAt& win, int64_t p, int64_t q) {
  PhaseTable pt;
  pt.p = p;
  pt.q = q;
  pt.n0.resize(p);
  pt.count_l.resize(p);
  pt.count_r.resize(p);
  std::vector<Taps> taps(p);
  for (int64_t ph = 0; ph < p; ++ph) {
    taps[ph] = TapsAt(k, ExactRegister(ph, p, q));
    pt.n0[ph] = taps[ph].n;
    pt.count_l[ph] = static_cast<int32_t>((k.nwin - taps[ph].off_l) / k.index_step);
    pt.count_r[ph] = static_cast<int32_t>((k.nwin - taps[ph].off_r) / k.index_step);
    pt.max_l = std::max<int64_t>(pt.max_l, pt.count_l[ph]);
    pt.max_r = std::max<int64_t>(pt.max_r, pt.count_r[ph]);
  }
  pt.wl.assign(static_cast<size_t>(p * pt.max_l), 0.0);
  pt.wr.assign(static_cast<size_t>(p * pt.max_r), 0.0);
  for (int64_t ph = 0; ph < p; ++ph) {
    const Taps& t = taps[ph];
    for (int64_t i = 0; i < pt.count_l[ph]; ++i) {
      const int64_t idx = t.off_l + i * k.index_step;
      pt.wl[ph * pt.max_l + i] = win.Win(idx) + t.eta_l * win.Delta(idx);  // as Tap()
    }
    for (int64_t i = 0; i < pt.count_r[ph]; ++i) {
      const int64_t idx = t.off_r + i * k.index_step;
      pt.wr[ph * pt.max_r + i] = win.Win(idx) + t.eta_r * win.Delta(idx);
    }
  }
  return pt;
}

// Output t alone from the phase table: resampy's tap counts (cut at the signal edges), weights
// and order; the same values as RunOne.
void ExactOne(const PhaseTable& pt, const float* x, int64_t n_orig, int64_t t, float* out) {
  const int64_t ph = t % pt.p;
  const int64_t n = pt.n0[ph] + (t / pt.p) * pt.q;
  const int64_t cl = std::min<int64_t>(n + 1, pt.count_l[ph]);
  const int64_t cr = std::max<int64_t>(0, std::min<int64_t>(n_orig - n - 1, pt.count_r[ph]));
  const double* wl = pt.wl.data() + ph * pt.max_l;
  const double* wr = pt.wr.data() + ph * pt.max_r;
  float acc = 0.0f;
  for (int64_t i = 0; i < cl; ++i) {
    acc = static_cast<float>(static_cast<double>(acc) + wl[i] * static_cast<double>(x[n - i]));
  }
  for (int64_t i = 0; i < cr; ++i) {
    acc = static_cast<float>(static_cast<double>(acc) + wr[i] * static_cast<double>(x[n + i + 1]));
  }
  *out = acc;
}

constexpr int kExactChains = 8;

// The lane kernels, one copy per SIMD level, and the copy this CPU runs.
namespace baseline {
#include "common/audio/resample_lanes.inc"
}  // namespace baseline
LODGE_SIMD_BEGIN_AVX2
namespace avx2 {
#include "common/audio/resample_lanes.inc"
}  // namespace avx2
LODGE_SIMD_END
LODGE_SIMD_BEGIN_AVX512
namespace avx512 {
#include "common/audio/resample_lanes.inc"
}  // namespace avx512
LODGE_SIMD_END

struct LaneKernels {
  decltype(&baseline::RunSuperBlock) super_block;
  decltype(&baseline::RunExactSuperBlock) exact_super_block;
};

const LaneKernels& Lanes() {
  static const LaneKernels kernels = PickForLevel<LaneKernels>(
      ActiveSimdLevel(), {avx512::RunSuperBlock, avx512::RunExactSuperBlock},
      {avx2::RunSuperBlock, avx2::RunExactSuperBlock},
      {baseline::RunSuperBlock, baseline::RunExactSuperBlock});
  return kernels;
}

// Work items [0, n_items) in contiguous ranges, one per thread (items are independent).
void RunSplit(int64_t n_items, int num_threads, const std::function<void(int64_t, int64_t)>& fn) {
  const int parts = static_cast<int>(std::clamp<int64_t>(num_threads, 1, n_items));
  ParallelRanges(n_items, parts, [&fn](int, int64_t w0, int64_t w1) { fn(w0, w1); });
}

std::string RateText(double sr) {
  std::string s = std::to_string(sr);
  return s;
}

}  // namespace

const char* ResampleFilterName(ResampleFilter filter) {
  return filter == ResampleFilter::kKaiserBest ? "kaiser_best" : "kaiser_fast";
}

std::vector<double> KaiserWindow(int64_t m, double beta) {
  if (m <= 0) return {};
  if (m == 1) return {1.0};
  std::vector<double> w(static_cast<size_t>(m));
  const double alpha = static_cast<double>(m - 1) / 2.0;
  const double denom = BesselI0(beta);
  for (int64_t i = 0; i < m; ++i) {
    const double r = (static_cast<double>(i) - alpha) / alpha;
    w[static_cast<size_t>(i)] = BesselI0(beta * std::sqrt(1.0 - r * r)) / denom;
  }
  return w;
}

const SincFilter& GetSincFilter(ResampleFilter filter) {
  if (filter == ResampleFilter::kKaiserBest) {
    static const SincFilter best = BuildSincFilter(kKaiserBestParams);
    return best;
  }
  static const SincFilter fast = BuildSincFilter(kKaiserFastParams);
  return fast;
}

namespace {

// Checks the rates and length; the output length floor(n * sr_new / sr_orig).
StatusOr<int64_t> ResampledLength(int64_t n, double sr_orig, double sr_new) {
  if (!(sr_orig > 0) || !std::isfinite(sr_orig)) {
    return InvalidArgumentError("resample: invalid sample rate sr_orig=" + RateText(sr_orig));
  }
  if (!(sr_new > 0) || !std::isfinite(sr_new)) {
    return InvalidArgumentError("resample: invalid sample rate sr_new=" + RateText(sr_new));
  }
  const double ratio = sr_new / sr_orig;
  const int64_t n_out = static_cast<int64_t>(static_cast<double>(n) * ratio);
  if (n < 1 || n_out < 1) {
    return InvalidArgumentError("resample: input signal length=" + std::to_string(n) +
                                " is too small to resample from " + RateText(sr_orig) + " to " +
                                RateText(sr_new));
  }
  return n_out;
}

// resampy's n_out outputs (ResampledLength) into y.
void ResampleInto(const float* x, int64_t n, double sr_orig, double sr_new,
                  const ResampleOptions& options, int64_t n_out, float* y) {
  const double ratio = sr_new / sr_orig;
  const SincFilter& filter = GetSincFilter(options.filter);
  const int64_t nwin = static_cast<int64_t>(filter.half_window.size());
  const bool down = ratio < 1.0;
  Kernel k;
  k.x = x;
  k.n_orig = n;
  k.wd = nullptr;
  k.nwin = nwin;
  k.scale = static_cast<double>(static_cast<float>(std::min(1.0, ratio)));
  k.num_table = static_cast<double>(filter.samples_per_crossing);
  k.index_step = static_cast<int64_t>(k.scale * k.num_table);
  const double time_increment = 1.0 / ratio;
  if (options.phase_locked_lanes) {
    if (const auto [p, q] = ExactPeriod(sr_orig, sr_new, time_increment, n_out); p > 0) {
      // No interp table: the phase table reads the half window itself.
      const PhaseTable pt = BuildPhaseTable(k, WindowAt{filter.half_window, ratio, down}, p, q);
      const int64_t span = p * ((kExactMinSpan + p - 1) / p);
      const int64_t block = span * kLanes;
      const int64_t n_blocks = n_out / block;
      const int64_t tail = n_blocks * block;
      const int64_t max_rows = (span / p) * q + pt.max_l + pt.max_r + 4;
      // Work item w < n_blocks: super-block w; w == n_blocks: the tail, one output at a time.
      RunSplit(n_blocks + 1, options.num_threads, [&](int64_t w0, int64_t w1) {
        HugeBuffer<double> xd(w0 < std::min(w1, n_blocks) ? static_cast<size_t>(max_rows * kLanes)
                                                          : 0);  // ~0.1 MB: heap
        for (int64_t w = w0; w < w1; ++w) {
          if (w < n_blocks) {
            Lanes().exact_super_block(k, pt, w * block, span, xd.data(), y);
          } else {
            for (int64_t t = tail; t < n_out; ++t) ExactOne(pt, x, n, t, y + t);
          }
        }
      });
      return;
    }
  }
  // interp_win (scaled by the ratio when downsampling) and interp_delta = diff(interp_win),
  // 0-padded.
  HugeBuffer<double> wd(static_cast<size_t>(2 * nwin));
  for (int64_t i = 0; i < nwin; ++i) {
    wd[2 * i] = down ? filter.half_window[i] * ratio : filter.half_window[i];
  }
  for (int64_t i = 0; i + 1 < nwin; ++i) wd[2 * i + 1] = wd[2 * (i + 1)] - wd[2 * i];
  wd[2 * nwin - 1] = 0.0;
  k.wd = wd.data();
  // The time register is a running float64 sum (not t / ratio): computed once, in order.
  HugeBuffer<double> tr(static_cast<size_t>(n_out));
  double reg = 0.0;
  for (int64_t t = 0; t < n_out; ++t) {
    tr[t] = reg;
    reg += time_increment;
  }
  const PhaseLock lock =
      options.phase_locked_lanes ? PlanPhaseLock(sr_orig, sr_new, n_out) : PhaseLock{};
  const int64_t block = lock.span * kLanes;
  const int64_t n_blocks = lock.span > 0 ? n_out / block : 0;
  const int64_t tail = n_blocks * block;  // outputs [tail, n_out) use the plain kernel
  // Work item w < n_blocks: super-block w; w == n_blocks: the tail.
  auto run_items = [&](int64_t w0, int64_t w1) {
    std::vector<float> scratch;
    for (int64_t w = w0; w < w1; ++w) {
      if (w < n_blocks) {
        Lanes().super_block(k, tr.data(), w * block, lock, scratch, y);
      } else if (tail < n_out) {
        RunKernel(k, tr.data() + tail, tail, n_out, y);
      }
    }
  };
  RunSplit(n_blocks + 1, options.num_threads, run_items);
}

}  // namespace

StatusOr<std::vector<float>> ResampyResample(const float* x, int64_t n, double sr_orig,
                                             double sr_new, const ResampleOptions& options) {
  LODGE_ASSIGN_OR_RETURN(const int64_t n_out, ResampledLength(n, sr_orig, sr_new));
  std::vector<float> y;
  ReserveHuge(y, static_cast<size_t>(n_out) + 1);  // + librosa's fix_length pad, no realloc
  y.resize(static_cast<size_t>(n_out));
  ResampleInto(x, n, sr_orig, sr_new, options, n_out, y.data());
  return y;
}

int64_t LibrosaResampledLength(int64_t n, double orig_sr, double target_sr) {
  if (orig_sr == target_sr) return n;
  return static_cast<int64_t>(std::ceil(static_cast<double>(n) * (target_sr / orig_sr)));
}

Status LibrosaResampleInto(const float* y, int64_t n, double orig_sr, double target_sr, bool scale,
                           const ResampleOptions& options, float* out) {
  if (orig_sr == target_sr) {
    std::copy(y, y + n, out);
    return OkStatus();
  }
  const double ratio = target_sr / orig_sr;
  const int64_t n_samples = LibrosaResampledLength(n, orig_sr, target_sr);
  LODGE_ASSIGN_OR_RETURN(const int64_t n_out, ResampledLength(n, orig_sr, target_sr));
  const int64_t kept = std::min(n_out, n_samples);
  if (kept == n_out) {
    ResampleInto(y, n, orig_sr, target_sr, options, n_out, out);
  } else {  // fix_length trims (never at the ratios used; kept for the contract)
    std::vector<float> full(static_cast<size_t>(n_out));
    ResampleInto(y, n, orig_sr, target_sr, options, n_out, full.data());
    std::copy(full.begin(), full.begin() + kept, out);
  }
  std::fill(out + kept, out + n_samples, 0.0f);  // util.fix_length: zero-pad
  if (scale) {
    // y_hat /= np.sqrt(ratio): float32 array op float64 scalar -> float32 (value-based casting).
    const float s = static_cast<float>(std::sqrt(ratio));
    for (int64_t i = 0; i < n_samples; ++i) out[i] /= s;
  }
  return OkStatus();
}

StatusOr<std::vector<float>> LibrosaResample(const float* y, int64_t n, double orig_sr,
                                             double target_sr, bool scale,
                                             const ResampleOptions& options) {
  if (orig_sr == target_sr) return std::vector<float>(y, y + n);
  const double ratio = target_sr / orig_sr;
  const int64_t n_samples = static_cast<int64_t>(std::ceil(static_cast<double>(n) * ratio));
  LODGE_ASSIGN_OR_RETURN(std::vector<float> out,
                         ResampyResample(y, n, orig_sr, target_sr, options));
  out.resize(static_cast<size_t>(n_samples), 0.0f);  // util.fix_length: zero-pad or trim
  if (scale) {
    // y_hat /= np.sqrt(ratio): float32 array op float64 scalar -> float32 (value-based casting).
    const float s = static_cast<float>(std::sqrt(ratio));
    for (float& v : out) v /= s;
  }
  return out;
}

}  // namespace lodge::audio
