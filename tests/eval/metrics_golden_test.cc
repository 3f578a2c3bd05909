// The dance metrics against the reference outputs of the original Python evaluators
// (../shared/golden/metrics, copied to tests/data/golden/metrics; metrics.json says what each
// file is). Tolerances: features 1e-6 relative (max |err| / max |ref|), booleans exact
// (feature means are k / (T-1), so 1e-6 relative also pins every count); FID 1e-6 relative to
// scipy's value and 1e-9 to the eigenvalue form; BAS, motion beats and PFC exact up to the
// last bits of a float64 sum.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "common/eval/beat_align.h"
#include "common/eval/fid.h"
#include "common/eval/foot.h"
#include "common/eval/geometric.h"
#include "common/eval/joints.h"
#include "common/eval/kinetic.h"
#include "tests/util/test_util.h"

namespace lodge::eval {
namespace {

constexpr char kDir[] = "golden/metrics/";

nlohmann::json Metrics() {
  std::ifstream in(testing::TestDataPath(std::string(kDir) + "metrics.json"));
  return nlohmann::json::parse(in);
}

// Sequence i of a (N, T, J, 3) float32 array.
Joints Sequence(const NpyArray& a, int64_t i) {
  Joints j;
  j.frames = a.shape[1];
  j.joints = static_cast<int>(a.shape[2]);
  const int64_t n = j.frames * j.joints * 3;
  const float* p = a.data<float>() + i * n;
  j.xyz.assign(p, p + n);
  return j;
}

FeatureMatrix Features(const std::string& name) {
  const NpyArray a = testing::LoadNpy(std::string(kDir) + name);
  FeatureMatrix m;
  m.rows = a.shape[0];
  m.cols = a.shape[1];
  m.data = a.ToFloat();
  return m;
}

double Rel(double a, double b) { return std::abs(a - b) / std::abs(b); }

template <typename Fn>
void ExpectFeatures(const std::string& golden, Fn fn, bool lodge) {
  const NpyArray joints = testing::LoadNpy(std::string(kDir) + "joints_small.npy");
  const NpyArray ref = testing::LoadNpy(std::string(kDir) + golden);
  ASSERT_EQ(joints.shape.size(), 4u);
  ASSERT_EQ(ref.shape[0], joints.shape[0]);
  for (int64_t i = 0; i < joints.shape[0]; ++i) {
    const Joints raw = Sequence(joints, i);
    const Joints prep = lodge ? LodgePrep(raw) : BailandoPrep(raw);
    const std::vector<float> got = fn(prep);
    ASSERT_EQ(static_cast<int64_t>(got.size()), ref.shape[1]);
    EXPECT_TRUE(testing::RelativelyClose(golden + " seq " + std::to_string(i), got.data(),
                                         ref.data<float>() + i * ref.shape[1], {ref.shape[1]},
                                         1e-6));
  }
}

TEST(KineticGolden, Bailando24Joints) {
  ExpectFeatures("kinetic_bailando24.npy", KineticFeatures, false);
}
TEST(KineticGolden, Lodge22Joints) { ExpectFeatures("kinetic_lodge22.npy", KineticFeatures, true); }

// Booleans exact: every mean is count / (T - 1), so equal means are equal counts.
TEST(GeometricGolden, Bailando24JointsExact) {
  ExpectFeatures("manual_bailando24.npy", GeometricFeatures, false);
  const NpyArray joints = testing::LoadNpy(std::string(kDir) + "joints_small.npy");
  const NpyArray ref = testing::LoadNpy(std::string(kDir) + "manual_bailando24.npy");
  for (int64_t i = 0; i < joints.shape[0]; ++i) {
    const std::vector<float> got = GeometricFeatures(BailandoPrep(Sequence(joints, i)));
    for (int d = 0; d < kGeometricDims; ++d)
      EXPECT_EQ(got[d], ref.data<float>()[i * kGeometricDims + d]) << "seq " << i << " dim " << d;
  }
}
TEST(GeometricGolden, Lodge22JointsExact) {
  const NpyArray joints = testing::LoadNpy(std::string(kDir) + "joints_small.npy");
  const NpyArray ref = testing::LoadNpy(std::string(kDir) + "manual_lodge22.npy");
  for (int64_t i = 0; i < joints.shape[0]; ++i) {
    const std::vector<float> got = GeometricFeatures(LodgePrep(Sequence(joints, i)));
    for (int d = 0; d < kGeometricDims; ++d)
      EXPECT_EQ(got[d], ref.data<float>()[i * kGeometricDims + d]) << "seq " << i << " dim " << d;
  }
}

TEST(NormalizeGolden, GtStatisticsOnBothSets) {
  const FeatureMatrix gt = Features("feat_gt_k.npy");
  const FeatureMatrix pred = Features("feat_predA_k.npy");
  const NormStats stats = ComputeNormStats(gt);
  const FeatureMatrix gt_n = ApplyNorm(gt, stats);
  const FeatureMatrix pred_n = ApplyNorm(pred, stats);
  const NpyArray ref_gt = testing::LoadNpy(std::string(kDir) + "norm_gt_k.npy");
  const NpyArray ref_pred = testing::LoadNpy(std::string(kDir) + "norm_predA_k.npy");
  EXPECT_TRUE(testing::RelativelyClose("norm_gt_k", gt_n.data.data(), ref_gt.data<float>(),
                                       ref_gt.shape, 1e-6));
  EXPECT_TRUE(testing::RelativelyClose("norm_predA_k", pred_n.data.data(), ref_pred.data<float>(),
                                       ref_pred.shape, 1e-6));
}

// eig_tol: vs the eigenvalue form of the refs (np.linalg.eigvals of the unregularised
// product). 1e-9 where the product is well-conditioned; where a covariance is singular (fewer
// sequences than dimensions, duplicate columns) the square roots of its rounding-level
// eigenvalues are noise of ~1e-8 relative in every method (scipy's own value and the refs'
// eigenvalue form differ by 1.4e-10 there), so 3e-8. A regularised case is compared with
// scipy's value only at 1e-9, as the refs' eigenvalue form is of the unregularised product.
struct FidCase {
  const char* key;
  const char* pred;
  const char* kind;
  bool regularised;
  double scipy_tol;
  double eig_tol;  // < 0: not comparable (regularised)
};

void ExpectFidDiv(const FidCase& c) {
  const nlohmann::json ref = Metrics()[c.key];
  const std::string k = c.kind;
  const FeatureMatrix gt = Features("feat_gt_" + k + ".npy");
  const FeatureMatrix pred = Features(std::string("feat_") + c.pred + "_" + k + ".npy");
  const NormStats stats = ComputeNormStats(gt);
  const FeatureMatrix gt_n = ApplyNorm(gt, stats);
  const FeatureMatrix pred_n = ApplyNorm(pred, stats);
  auto fid = Fid(pred_n, gt_n);
  ASSERT_TRUE(fid.ok()) << fid.status().ToString();
  const double scipy_value = ref["fid_" + k].get<double>();
  const double eig_value = ref["fid_" + k + "_eigvals_formula"].get<double>();
  SCOPED_TRACE(std::string(c.key) + " fid_" + k);
  EXPECT_EQ(fid->regularised, c.regularised);
  EXPECT_LE(Rel(fid->fid, scipy_value), c.scipy_tol) << fid->fid << " vs scipy " << scipy_value;
  if (c.eig_tol > 0) {
    EXPECT_LE(Rel(fid->fid, eig_value), c.eig_tol) << fid->fid << " vs eigvals " << eig_value;
  }
  EXPECT_LE(Rel(Diversity(pred_n), ref["div_" + k].get<double>()), 1e-6);
  EXPECT_LE(Rel(Diversity(gt_n), ref["div_" + k + "_gt"].get<double>()), 1e-6);
}

TEST(FidGolden, FullRankKinetic) {
  ExpectFidDiv({"fid_div_predA_vs_gt", "predA", "k", false, 1e-9, 1e-9});
}
// Five geometric columns are constant in both sets (exactly zero after normalisation): exact
// zero eigenvalues that scipy handles, so no regularisation, as the refs say.
TEST(FidGolden, GeometricWithSharedConstantColumns) {
  ExpectFidDiv({"fid_div_predA_vs_gt", "predA", "m", false, 1e-8, 3e-8});
}
// 20 predicted sequences < 72 dims: a rank-19 covariance, yet scipy's sqrtm stays finite (a
// complex result, fid_k_imag -6.4e-7): the plain path.
TEST(FidGolden, RankDeficientKineticPlainPath) {
  ExpectFidDiv({"fid_div_predB_vs_gt", "predB", "k", false, 3e-8, 3e-8});
}
// GT columns constant where predB's vary: the normalised prediction explodes (1e10 scale),
// scipy's sqrtm fails and the reference regularises; fid_m ~1.3e15 as in the refs.
TEST(FidGolden, ConstantGtColumnExplodesRegularisedPath) {
  ExpectFidDiv({"fid_div_predB_vs_gt", "predB", "m", true, 1e-9, -1});
  const nlohmann::json ref = Metrics()["fid_div_predB_vs_gt"];
  EXPECT_TRUE(ref["eps_regularised_path_taken"].get<bool>());
  EXPECT_GT(ref["fid_m"].get<double>(), 1e15);
}

TEST(FidGolden, ToyFloat64Inputs) {
  const nlohmann::json ref = Metrics();
  const FeatureMatrix x1 = Features("fid_toy_x1.npy");
  const FeatureMatrix x2 = Features("fid_toy_x2.npy");
  EXPECT_LE(Rel(Diversity(x1), ref["div_toy_x1"].get<double>()), 1e-6);
  auto fid = Fid(x1, x2);
  ASSERT_TRUE(fid.ok());
  EXPECT_LE(Rel(fid->fid, ref["fid_toy"].get<double>()), 1e-6) << fid->fid;
}

TEST(BasGolden, MotionBeatsAndBothVariants) {
  const nlohmann::json ref = Metrics()["bas"];
  const NpyArray joints = testing::LoadNpy(std::string(kDir) + "joints_small.npy");
  const NpyArray beats_npy = testing::LoadNpy(std::string(kDir) + "bas_music_beats.npy");
  const std::vector<int64_t> music(beats_npy.data<int64_t>(),
                                   beats_npy.data<int64_t>() + beats_npy.num_elements());
  double sum_trunc = 0, sum_full = 0;
  for (int64_t i = 0; i < joints.shape[0]; ++i) {
    const nlohmann::json& r = ref["per_seq"][i];
    const Joints j = BailandoPrep(Sequence(joints, i));
    const std::vector<int64_t> mb = MotionBeats(j);
    EXPECT_EQ(mb, r["motion_beats"].get<std::vector<int64_t>>()) << "seq " << i;
    const int64_t length = static_cast<int64_t>(MeanJointSpeed(j).size());
    EXPECT_EQ(length, r["len_kinetic_vel"].get<int64_t>());
    auto trunc = BeatAlignScore(TruncateBeats(music, length), mb);
    auto full = BeatAlignScore(music, mb);
    ASSERT_TRUE(trunc.ok() && full.ok());
    EXPECT_NEAR(*trunc, r["ba_bailando_truncated"].get<double>(), 1e-15) << "seq " << i;
    EXPECT_NEAR(*full, r["ba_untruncated"].get<double>(), 1e-15) << "seq " << i;
    sum_trunc += *trunc;
    sum_full += *full;
  }
  EXPECT_NEAR(sum_trunc / 10, ref["mean_bailando_truncated"].get<double>(), 1e-15);
  EXPECT_NEAR(sum_full / 10, ref["mean_untruncated"].get<double>(), 1e-15);
}

TEST(PfcGolden, EdgeScore) {
  const nlohmann::json ref = Metrics();
  const NpyArray joints = testing::LoadNpy(std::string(kDir) + "pfc_joints_zup.npy");
  double sum = 0;
  for (int64_t i = 0; i < joints.shape[0]; ++i) {
    const double s = PfcScore(Sequence(joints, i));
    EXPECT_LE(Rel(s, ref["pfc_per_seq_transcription"][i].get<double>()), 1e-6) << "seq " << i;
    sum += s;
  }
  const double pfc = sum / static_cast<double>(joints.shape[0]) * kPfcScale;
  EXPECT_LE(Rel(pfc, ref["pfc_edge"].get<double>()), 1e-12) << pfc;
}

}  // namespace
}  // namespace lodge::eval
