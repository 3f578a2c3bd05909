// lodge::chroma against librosa 0.7.2 (tests/data/golden/features/0.7.2 and fullsong/):
// tuning estimate, |CQT| (battle), raw folded chroma and CENS on the clips and the full song.
// Inputs: the clips' 15360 Hz WAVs (decoded by lodge::audio) and the full song's golden
// y_15360.npy (librosa's own resampled signal), so this tests chroma alone.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/audio/audio_file.h"
#include "common/audio/resample.h"
#include "common/audio/stft.h"
#include "common/base/file_util.h"
#include "common/chroma/chroma_cens.h"
#include "common/chroma/cqt.h"
#include "common/chroma/tuning.h"
#include "tests/util/test_util.h"

namespace lodge::chroma {
namespace {

constexpr double kSr = 15360;
constexpr int kHop = 512;
constexpr double kCensTol = 1e-3;  // issue #3: chroma within 1e-3

nlohmann::json ClipSummary(const std::string& clip) {
  std::ifstream in(lodge::testing::TestDataPath("golden/features/0.7.2/summary.json"));
  EXPECT_TRUE(in.good());
  return nlohmann::json::parse(in)["clips"][clip];
}

std::vector<float> LoadClip(const std::string& clip) {
  const std::string wav = clip == "battle_edge5s" ? "battle" : clip;
  StatusOr<audio::MonoAudio> a =
      audio::DecodeMono(lodge::testing::TestDataPath("golden/features/audio/" + wav + ".wav"));
  EXPECT_TRUE(a.ok()) << a.status().ToString();
  if (!a.ok()) return {};
  EXPECT_EQ(a->sample_rate, 15360);
  std::vector<float> y = std::move(a->samples);
  const nlohmann::json s = ClipSummary(clip);
  if (!s["crop_samples"].is_null()) y.resize(s["crop_samples"].get<size_t>());
  EXPECT_EQ(y.size(), s["n_samples"].get<size_t>());
  return y;
}

// Reads a 2-D golden .npy as a row-major double matrix (librosa saves chroma_raw, chroma_cens
// and cqt_mag in Fortran order; ReadNpy returns every array in C order).
MatrixRMd LoadMatrix(const std::string& relative) {
  const std::string path = lodge::testing::TestDataPath(relative);
  StatusOr<NpyArray> a = ReadNpy(path);
  EXPECT_TRUE(a.ok()) << a.status().ToString();
  if (!a.ok() || a->shape.size() != 2) {
    ADD_FAILURE() << path << ": expected a 2-D array";
    return MatrixRMd();
  }
  const std::vector<double> v = a->ToDouble();
  MatrixRMd m(a->shape[0], a->shape[1]);
  std::copy(v.begin(), v.end(), m.data());
  return m;
}

// max |m| (a plain loop: GCC 12 warns falsely inside Eigen's AVX-512 max reduction).
double MaxAbs(const MatrixRMd& m) {
  double v = 0;
  for (int64_t i = 0; i < m.size(); ++i) v = std::max(v, std::abs(m.data()[i]));
  return v;
}

struct Diff {
  double max_abs = 0;
  int64_t n_over = 0;  // values with |a - b| > tol
  int64_t worst = -1;
};
Diff Compare(const MatrixRMd& a, const MatrixRMd& b, double tol) {
  Diff d;
  EXPECT_EQ(a.rows(), b.rows());
  EXPECT_EQ(a.cols(), b.cols());
  if (a.rows() != b.rows() || a.cols() != b.cols()) return d;
  for (int64_t i = 0; i < a.size(); ++i) {
    const double e = std::abs(a.data()[i] - b.data()[i]);
    if (!(e <= tol)) ++d.n_over;
    if (!(e <= d.max_abs)) {
      d.max_abs = e;
      d.worst = i;
    }
  }
  return d;
}

class ClipTest : public ::testing::TestWithParam<std::string> {};

TEST_P(ClipTest, TuningEstimate) {
  const std::string clip = GetParam();
  const std::vector<float> y = LoadClip(clip);
  StatusOr<double> tuning = EstimateTuning(y, kSr, 12);
  ASSERT_TRUE(tuning.ok()) << tuning.status().ToString();
  // The tuning is a histogram bin edge: it must be the same edge.
  EXPECT_NEAR(*tuning, ClipSummary(clip)["tuning_estimate"].get<double>(), 1e-12);
}

TEST_P(ClipTest, ChromaAndCens) {
  const std::string clip = GetParam();
  const std::vector<float> y = LoadClip(clip);
  StatusOr<ChromaCensResult> r = ChromaCensDetailed(y, kSr, kHop);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const int64_t n_frames = 1 + static_cast<int64_t>(y.size()) / kHop;
  ASSERT_EQ(r->cens.rows(), n_frames);
  ASSERT_EQ(r->cens.cols(), 12);

  // Raw folded |CQT| (golden stored as float32): relative to the block maximum.
  const MatrixRMd raw = LoadMatrix("golden/features/0.7.2/" + clip + "/chroma_raw.npy");
  const double raw_max = MaxAbs(raw);
  const Diff dr = Compare(r->chroma, raw, 1e-4 * raw_max);
  EXPECT_EQ(dr.n_over, 0) << clip << " raw chroma: max |diff| " << dr.max_abs << " (block max "
                          << raw_max << ") at flat index " << dr.worst;

  const MatrixRMd cens = LoadMatrix("golden/features/0.7.2/" + clip + "/chroma_cens.npy");
  const Diff dc = Compare(r->cens, cens, kCensTol);
  EXPECT_EQ(dc.n_over, 0) << clip << " CENS: " << dc.n_over << " values over " << kCensTol
                          << ", max |diff| " << dc.max_abs << " at flat index " << dc.worst;
  RecordProperty("cens_max_abs_diff", std::to_string(dc.max_abs));
  std::printf("[%s] raw chroma max|diff| %.3g (max %.3g); CENS max|diff| %.3g, %lld > %g\n",
              clip.c_str(), dr.max_abs, raw_max, dc.max_abs, static_cast<long long>(dc.n_over),
              kCensTol);
}

// CENS alone, from librosa's own raw chroma: isolates L1/quantisation/smoothing/L2.
TEST_P(ClipTest, CensFromGoldenChroma) {
  const std::string clip = GetParam();
  const MatrixRMd raw = LoadMatrix("golden/features/0.7.2/" + clip + "/chroma_raw.npy");
  const MatrixRMd cens = LoadMatrix("golden/features/0.7.2/" + clip + "/chroma_cens.npy");
  const Diff d = Compare(CensFromChroma(raw), cens, kCensTol);
  // The golden raw chroma is float32-rounded; a value within 1e-7 of a quantisation step could
  // flip, none does on these clips.
  EXPECT_EQ(d.n_over, 0) << clip << ": max |diff| " << d.max_abs;
}

INSTANTIATE_TEST_SUITE_P(Golden072, ClipTest,
                         ::testing::Values("battle", "elvish", "click120", "battle_edge5s"));

// |CQT| of battle, all 84 bins: each octave's rows relative to that octave's maximum, so the
// lowest octaves (after six kaiser_fast halvings) are checked as strictly as the top one.
TEST(Cqt, BattleMagnitude) {
  const std::vector<float> y = LoadClip("battle");
  StatusOr<std::shared_ptr<const CqtFilterbank>> fb =
      CqtFilterbank::Create(kSr, kHop, TunedFmin(kC1Hz, 0.0, 12), 84, 12);
  ASSERT_TRUE(fb.ok()) << fb.status().ToString();
  EXPECT_EQ((*fb)->n_fft(), 128);
  EXPECT_EQ((*fb)->n_octaves(), 7);
  StatusOr<MatrixRMd> mag = CqtMagnitude(**fb, y);
  ASSERT_TRUE(mag.ok()) << mag.status().ToString();
  const MatrixRMd ref = LoadMatrix("golden/features/0.7.2/battle/cqt_mag.npy");
  ASSERT_EQ(mag->rows(), ref.rows());
  ASSERT_EQ(mag->cols(), ref.cols());
  for (int o = 0; o < 7; ++o) {
    const MatrixRMd a = mag->middleRows(12 * o, 12);
    const MatrixRMd b = ref.middleRows(12 * o, 12);
    const double bmax = MaxAbs(b);
    const double err = MaxAbs(a - b);
    std::printf("CQT octave rows %2d..%2d: max|diff| %.3g, rel %.3g\n", 12 * o, 12 * o + 11, err,
                err / bmax);
    EXPECT_LE(err, 1e-5 * bmax) << "CQT rows " << 12 * o << ".." << 12 * o + 11;
  }
}

// The fused CqtMagnitudeInto (halvings into one buffer, octave frames projected as computed)
// equals CqtMagnitude to the last ulp, on 1 and 3 threads.
TEST(Cqt, IntoEqualsCqtMagnitude) {
  const std::vector<float> y = LoadClip("battle");
  auto fb = CqtFilterbank::Create(kSr, kHop, TunedFmin(kC1Hz, -0.02, 12), 84, 12);
  ASSERT_TRUE(fb.ok());
  StatusOr<MatrixRMd> ref = CqtMagnitude(**fb, y);
  ASSERT_TRUE(ref.ok());
  ASSERT_EQ(CqtFrames(**fb, static_cast<int64_t>(y.size())), ref->cols());
  for (int threads : {1, 3}) {
    MatrixRMd mag(ref->rows(), ref->cols());
    ASSERT_TRUE(CqtMagnitudeInto(**fb, y, threads, mag).ok());
    // Bit for bit on this (AVX-512) machine; an AVX2 build sums the reference's Eigen products
    // in another order (measured there: 8.9e-16 of max 5.15), hence the last-ulp tolerance.
    EXPECT_LE((mag - *ref).cwiseAbs().maxCoeff(), 1e-14 * ref->cwiseAbs().maxCoeff()) << threads;
  }
  MatrixRMd wrong(84, 3);
  EXPECT_EQ(CqtMagnitudeInto(**fb, y, 1, wrong).code(), StatusCode::kInvalidArgument);
}

// The default octave decimator (the resampler's 2:1 fast path) against the plain per-output
// resampy kernel of lodge::audio: bit-identical.
TEST(OctaveDecimator, BitIdenticalToGeneralResampler) {
  const OctaveDecimator halve = KaiserFastOctaveDecimator();
  audio::ResampleOptions plain;
  plain.filter = audio::ResampleFilter::kKaiserFast;
  plain.phase_locked_lanes = false;  // the plain per-output resampy kernel as the reference
  std::vector<int64_t> lengths = {2,  3,  4,  5,   47,  48,   49,   95,   96,
                                  97, 98, 99, 100, 101, 1000, 1001, 9000, 20001};
  uint32_t state = 12345;
  for (int64_t n : lengths) {
    std::vector<float> x(n);
    for (float& v : x) {
      state = state * 1664525u + 1013904223u;
      v = static_cast<float>(state >> 8) / 16777216.0f - 0.5f;
    }
    StatusOr<std::vector<float>> ref = audio::LibrosaResample(x.data(), n, 2.0, 1.0, true, plain);
    StatusOr<std::vector<float>> got = halve(x);
    ASSERT_TRUE(ref.ok() && got.ok()) << n;
    EXPECT_EQ(*got, *ref) << "n = " << n;
  }
  // Six halvings of a real clip.
  std::vector<float> cur = LoadClip("battle");
  for (int i = 1; i < 7; ++i) {
    StatusOr<std::vector<float>> ref =
        audio::LibrosaResample(cur.data(), static_cast<int64_t>(cur.size()), 2.0, 1.0, true, plain);
    StatusOr<std::vector<float>> got = halve(cur);
    ASSERT_TRUE(ref.ok() && got.ok());
    ASSERT_EQ(*got, *ref) << "octave " << i;
    cur = std::move(*got);
  }
  EXPECT_FALSE(halve(std::vector<float>(1, 0.f)).ok());
}

TEST(FullSong, Cens) {
  const NpyArray y_npy = lodge::testing::LoadNpy("golden/features/fullsong/revelation/y_15360.npy");
  const std::vector<float> y = y_npy.ToFloat();
  ASSERT_EQ(y.size(), 1193692u);
  StatusOr<MatrixRMd> cens = ChromaCens(y, kSr, kHop);
  ASSERT_TRUE(cens.ok()) << cens.status().ToString();
  const MatrixRMd ref = LoadMatrix("golden/features/fullsong/revelation/chroma_cens.npy");
  const Diff d = Compare(*cens, ref, kCensTol);
  std::printf("[fullsong] CENS max|diff| %.3g, %lld values > %g of %lld\n", d.max_abs,
              static_cast<long long>(d.n_over), kCensTol, static_cast<long long>(ref.size()));
  EXPECT_EQ(d.n_over, 0) << "max |diff| " << d.max_abs << " at flat index " << d.worst;
}

// The features assembly passes its own |STFT| (PowerSpectrogram power 1): same result.
TEST(PrecomputedMagnitude, SameCensAndShapeCheck) {
  const std::vector<float> y = LoadClip("elvish");
  StatusOr<MatrixRM> mag = audio::PowerSpectrogram(y.data(), static_cast<int64_t>(y.size()), {}, 1);
  ASSERT_TRUE(mag.ok()) << mag.status().ToString();
  StatusOr<ChromaCensResult> a = ChromaCensDetailed(y, kSr, kHop);
  StatusOr<ChromaCensResult> b = ChromaCensDetailed(y, kSr, kHop, &*mag);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->tuning, b->tuning);
  EXPECT_NEAR(b->tuning, -0.02, 1e-12);
  EXPECT_EQ(MaxAbs(a->cens - b->cens), 0.0);
  const MatrixRM wrong = mag->topRows(mag->rows() - 1);
  StatusOr<MatrixRMd> bad = ChromaCens(y, kSr, kHop, &wrong);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("|STFT|"), std::string::npos) << bad.status().message();
}

TEST(BadInput, ClearErrors) {
  EXPECT_FALSE(ChromaCens({}, kSr, kHop).ok());
  std::vector<float> y(20000, 0.1f);
  y[123] = std::numeric_limits<float>::infinity();
  StatusOr<MatrixRMd> r = ChromaCens(y, kSr, kHop);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("123"), std::string::npos) << r.status().message();
  EXPECT_FALSE(ChromaCens(std::vector<float>(20000, 0.f), kSr, 0).ok());
  EXPECT_FALSE(ChromaCens(std::vector<float>(20000, 0.f), -1, kHop).ok());
  // hop 100 is not a multiple of 2^6.
  EXPECT_FALSE(ChromaCens(std::vector<float>(20000, 0.f), kSr, 100).ok());
  EXPECT_FALSE(CqtFilterbank::Create(kSr, kHop, 0.0, 84, 12).ok());
  // A pass band beyond Nyquist.
  EXPECT_FALSE(CqtFilterbank::Create(4000, kHop, kC1Hz, 84, 12).ok());
}

TEST(EdgeCases, SilenceAndShortSignals) {
  // Silence: zero CQT, CENS frames stay zero (no NaN).
  StatusOr<MatrixRMd> z = ChromaCens(std::vector<float>(15360, 0.f), kSr, kHop);
  ASSERT_TRUE(z.ok()) << z.status().ToString();
  EXPECT_EQ(z->rows(), 31);
  EXPECT_TRUE(z->allFinite());
  EXPECT_EQ(MaxAbs(*z), 0.0);
  // 0.1 s of a tone: reflect padding longer than the lowest octave's signal still works.
  std::vector<float> tone(1536);
  for (size_t i = 0; i < tone.size(); ++i) tone[i] = std::sin(2 * 3.14159265 * 440 * i / kSr);
  StatusOr<MatrixRMd> t = ChromaCens(tone, kSr, kHop);
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  EXPECT_EQ(t->rows(), 4);
  EXPECT_TRUE(t->allFinite());
  // The recursion halves six times and librosa needs >= 2 samples before each halving:
  // ceil(n / 32) >= 2, so 33 samples is the shortest input, 32 an error naming the length.
  StatusOr<MatrixRMd> ok33 = ChromaCens(std::vector<float>(33, 0.5f), kSr, kHop);
  ASSERT_TRUE(ok33.ok()) << ok33.status().ToString();
  EXPECT_EQ(ok33->rows(), 1);
  EXPECT_TRUE(ok33->allFinite());
  StatusOr<MatrixRMd> bad32 = ChromaCens(std::vector<float>(32, 0.5f), kSr, kHop);
  ASSERT_FALSE(bad32.ok());
  EXPECT_NE(bad32.status().message().find("too short"), std::string::npos)
      << bad32.status().message();
  EXPECT_NE(bad32.status().message().find("32 samples"), std::string::npos)
      << bad32.status().message();
}

}  // namespace
}  // namespace lodge::chroma
