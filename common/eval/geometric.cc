#include "common/eval/geometric.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "common/base/check.h"

namespace lodge::eval {
namespace {

using V3 = std::array<float, 3>;
using D3 = std::array<double, 3>;

// SMPL rest joints hard-coded in manual_new.ManualFeatures.__init__ (metres): the scale
// constants hl = |lshoulder - lelbow|, sw = |lshoulder - rshoulder|, hw = |lhip - rhip| are
// computed from them in float64 as upstream does.
constexpr D3 kRestLShoulder = {1.99113488e-01, 2.36807942e-01, -1.80702247e-02};
constexpr D3 kRestLElbow = {4.54445392e-01, 2.21158922e-01, -4.10167128e-02};
constexpr D3 kRestRShoulder = {-1.91692337e-01, 2.36928746e-01, -1.23055102e-02};
constexpr D3 kRestLHip = {5.64076714e-02, -3.23069185e-01, 1.09197125e-02};
constexpr D3 kRestRHip = {-6.24834076e-02, -3.31302464e-01, 1.50412619e-02};

double Dist(const D3& a, const D3& b) {
  const double x = a[0] - b[0], y = a[1] - b[1], z = a[2] - b[2];
  return std::sqrt(x * x + y * y + z * z);
}

V3 Sub(const V3& a, const V3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
float Dot(const V3& a, const V3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
float Norm(const V3& a) { return std::sqrt(Dot(a, a)); }
V3 Cross(const V3& a, const V3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

class Frame {
 public:
  Frame(const Joints& joints, int64_t t) : joints_(joints), t_(t) {
    float lo = joints.at(t, 0)[1];
    for (int j = 1; j < joints.joints; ++j) lo = std::min(lo, joints.at(t, j)[1]);
    y_min_ = lo;
  }
  V3 P(int j) const { return Get(t_, j); }
  V3 Prev(int j) const { return Get(t_ - 1, j); }
  double y_min() const { return y_min_; }

  // move(j1, j2, j3, ., th): velocity of j3 relative to j1 along j2 - j1.
  bool Move(int j1, int j2, int j3, double th) const {
    const V3 vel = Sub(Sub(P(j3), P(j1)), Sub(Prev(j3), Prev(j1)));
    const V3 dir = Sub(P(j2), P(j1));
    const float along = Dot(vel, dir) / Norm(dir);
    return static_cast<double>(along) / kGeometricTimePerFrame > th;
  }
  // nmove(j1, j2, j3, p, th): velocity of p relative to j1 along (j3 - j1) x (j2 - j1).
  bool NMove(int j1, int j2, int j3, int p, double th) const {
    const V3 vel = Sub(Sub(P(p), P(j1)), Sub(Prev(p), Prev(j1)));
    const V3 dir = Cross(Sub(P(j3), P(j1)), Sub(P(j2), P(j1)));
    const float along = Dot(vel, dir) / Norm(dir);
    return static_cast<double>(along) / kGeometricTimePerFrame > th;
  }
  // plane(a, b, c, p, th): signed distance of p from the plane through a with normal
  // (c - a) x (b - a).
  bool Plane(int a, int b, int c, int p, double th) const {
    const V3 n = Cross(Sub(P(c), P(a)), Sub(P(b), P(a)));
    return static_cast<double>(Dot(n, Sub(P(p), P(a))) / Norm(n)) > th;
  }
  // nplane(n1, n2, a, p, th): distance of p from the plane through a with normal n2 - n1.
  bool NPlane(int n1, int n2, int a, int p, double th) const {
    const V3 n = Sub(P(n2), P(n1));
    return static_cast<double>(Dot(n, Sub(P(p), P(a))) / Norm(n)) > th;
  }
  // nplane(zero, +-y_unit, y_min, p, th): (p - y_min) . (0, sign, 0) in float64.
  bool HeightAboveMin(int p, double sign, double th) const {
    const double d = static_cast<double>(P(p)[1]) - y_min_;
    return sign * d > th;
  }
  // angle(j1, j2, k1, k2, (lo, hi)), float32 throughout, NaN -> false.
  bool Angle(int j1, int j2, int k1, int k2, float lo, float hi) const {
    const V3 a = Sub(P(j2), P(j1));
    const V3 b = Sub(P(k2), P(k1));
    const float c = Dot(a, b) / (Norm(a) * Norm(b));
    // np.degrees on float32: x * (180.0f / NPY_PIf).
    const float deg = std::acos(c) * (180.0f / static_cast<float>(M_PI));
    return lo < deg && deg < hi;
  }
  // angle(j1, j2, zero, y_unit, (lo, hi)): the int64 y_unit promotes the dot to float64.
  bool AngleToUp(int j1, int j2, double lo, double hi) const {
    const V3 a = Sub(P(j2), P(j1));
    const double c = static_cast<double>(a[1]) / static_cast<double>(Norm(a));
    const double deg = std::acos(c) * (180.0 / M_PI);
    return lo < deg && deg < hi;
  }
  bool Fast(int j, double th) const {
    return static_cast<double>(Norm(Sub(P(j), Prev(j)))) / kGeometricTimePerFrame > th;
  }

 private:
  V3 Get(int64_t t, int j) const {
    const float* p = joints_.at(t, j);
    return {p[0], p[1], p[2]};
  }
  const Joints& joints_;
  int64_t t_;
  double y_min_ = 0;
};

}  // namespace

std::vector<uint8_t> GeometricFrameFlags(const Joints& joints) {
  LODGE_CHECK(joints.frames >= 2 && joints.joints >= kLodgeJoints, "GeometricFeatures: shape");
  const double hl = Dist(kRestLShoulder, kRestLElbow);
  const double sw = Dist(kRestLShoulder, kRestRShoulder);
  const double hw = Dist(kRestLHip, kRestRHip);
  std::vector<uint8_t> flags;
  flags.reserve((joints.frames - 1) * kGeometricDims);
  for (int64_t t = 1; t < joints.frames; ++t) {
    const Frame f(joints, t);
    const bool row[kGeometricDims] = {
        f.NMove(kNeck, kRHip, kLHip, kRWrist, 1.8 * hl),
        f.NMove(kNeck, kLHip, kRHip, kLWrist, 1.8 * hl),
        f.NPlane(kChest, kNeck, kNeck, kRWrist, 0.2 * hl),
        f.NPlane(kChest, kNeck, kNeck, kLWrist, 0.2 * hl),
        f.Move(kBelly, kChest, kChest, 1.8 * hl),
        f.Move(kBelly, kChest, kChest, 1.8 * hl),
        f.Angle(kRElbow, kRShoulder, kRElbow, kRWrist, 0, 110),
        f.Angle(kLElbow, kLShoulder, kLElbow, kLWrist, 0, 110),
        f.NPlane(kLShoulder, kRShoulder, kLWrist, kRWrist, 2.5 * sw),
        f.Move(kLWrist, kRWrist, kRWrist, 1.4 * hl),
        f.Move(kRWrist, kRoot, kLWrist, 1.4 * hl),
        f.Move(kLWrist, kRoot, kRWrist, 1.4 * hl),
        f.Fast(kRWrist, 2.5 * hl),
        f.Fast(kLWrist, 2.5 * hl),
        f.Plane(kRoot, kLHip, kLToes, kRAnkle, 0.38 * hl),
        f.Plane(kRoot, kRHip, kRToes, kLAnkle, 0.38 * hl),
        f.HeightAboveMin(kRAnkle, 1.0, 1.2 * hl),
        f.HeightAboveMin(kLAnkle, 1.0, 1.2 * hl),
        f.NPlane(kLHip, kRHip, kLAnkle, kRAnkle, 2.1 * hw),
        f.Angle(kRKnee, kRHip, kRKnee, kRAnkle, 0, 110),
        f.Angle(kLKnee, kLHip, kLKnee, kLAnkle, 0, 110),
        f.Fast(kRAnkle, 2.5 * hl),
        f.Fast(kLAnkle, 2.5 * hl),
        f.Angle(kNeck, kRoot, kRShoulder, kRElbow, 25, 180),
        f.Angle(kNeck, kRoot, kLShoulder, kLElbow, 25, 180),
        f.Angle(kNeck, kRoot, kRHip, kRKnee, 50, 180),
        f.Angle(kNeck, kRoot, kLHip, kLKnee, 50, 180),
        f.Plane(kRAnkle, kNeck, kLAnkle, kRoot, 0.5 * hl),
        f.AngleToUp(kNeck, kRoot, 70, 110),
        f.HeightAboveMin(kRWrist, -1.0, -1.2 * hl),
        f.HeightAboveMin(kLWrist, -1.0, -1.2 * hl),
        f.Fast(kRoot, 2.3 * hl),
    };
    for (bool b : row) flags.push_back(b ? 1 : 0);
  }
  return flags;
}

std::vector<float> GeometricFeatures(const Joints& joints) {
  const std::vector<uint8_t> flags = GeometricFrameFlags(joints);
  const int64_t n = joints.frames - 1;
  std::vector<float> out(kGeometricDims);
  for (int d = 0; d < kGeometricDims; ++d) {
    int64_t count = 0;
    for (int64_t t = 0; t < n; ++t) count += flags[t * kGeometricDims + d];
    // numpy's float32 mean: an exact integer sum divided in float32.
    out[d] = static_cast<float>(count) / static_cast<float>(n);
  }
  return out;
}

}  // namespace lodge::eval
