// lodge::chroma against librosa 0.7.2 (tests/data/golden/features/0.7.2 and fullsong/):
// tuning estimate, |CQT| (battle), raw folded chroma and CENS on the clips and the full song.
// Inputs: the clips' 15360 Hz WAVs (decoded by lodge::audio) and the full song's golden
// y_15360.npy (librosa's own resampled signal), so this tests chroma alone.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/audio/audio_file.h"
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

// Reads a 2-D golden .npy as a row-major double matrix. librosa saves several of these
// (chroma_raw, chroma_cens, cqt_mag) in Fortran order, which lodge::ReadNpy rejects: the header
// flag is flipped in memory (same length) and the column-major data transposed.
MatrixRMd LoadMatrix(const std::string& relative) {
  const std::string path = lodge::testing::TestDataPath(relative);
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in.good()) << path;
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string f_true = "'fortran_order': True, ";
  const std::string f_false = "'fortran_order': False,";
  const size_t pos = bytes.find(f_true);
  const bool fortran = pos != std::string::npos && pos < 256;
  if (fortran) bytes.replace(pos, f_true.size(), f_false);
  StatusOr<NpyArray> a = ParseNpy(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), path);
  EXPECT_TRUE(a.ok()) << a.status().ToString();
  if (!a.ok() || a->shape.size() != 2) {
    ADD_FAILURE() << path << ": expected a 2-D array";
    return MatrixRMd();
  }
  const std::vector<double> v = a->ToDouble();
  const int64_t rows = a->shape[0];
  const int64_t cols = a->shape[1];
  MatrixRMd m(rows, cols);
  for (int64_t r = 0; r < rows; ++r) {
    for (int64_t c = 0; c < cols; ++c) m(r, c) = fortran ? v[c * rows + r] : v[r * cols + c];
  }
  return m;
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
  const double raw_max = raw.cwiseAbs().maxCoeff();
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
    const double bmax = b.cwiseAbs().maxCoeff();
    const double err = (a - b).cwiseAbs().maxCoeff();
    std::printf("CQT octave rows %2d..%2d: max|diff| %.3g, rel %.3g\n", 12 * o, 12 * o + 11, err,
                err / bmax);
    EXPECT_LE(err, 1e-5 * bmax) << "CQT rows " << 12 * o << ".." << 12 * o + 11;
  }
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
  EXPECT_EQ(z->cwiseAbs().maxCoeff(), 0.0);
  // 0.1 s of a tone: reflect padding longer than the lowest octave's signal still works.
  std::vector<float> tone(1536);
  for (size_t i = 0; i < tone.size(); ++i) tone[i] = std::sin(2 * 3.14159265 * 440 * i / kSr);
  StatusOr<MatrixRMd> t = ChromaCens(tone, kSr, kHop);
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  EXPECT_EQ(t->rows(), 4);
  EXPECT_TRUE(t->allFinite());
  // A handful of samples.
  StatusOr<MatrixRMd> few = ChromaCens(std::vector<float>(5, 0.5f), kSr, kHop);
  if (few.ok()) {
    EXPECT_TRUE(few->allFinite());
  } else {
    EXPECT_NE(few.status().message().find("chroma_cens"), std::string::npos);
  }
}

}  // namespace
}  // namespace lodge::chroma
