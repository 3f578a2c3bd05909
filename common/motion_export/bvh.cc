#include "common/motion_export/bvh.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "common/base/file_util.h"

namespace lodge::motion {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;
// |cos(y)| below this is treated as gimbal lock.
constexpr double kGimbalEps = 1e-9;
// End Site stub lengths (display only), metres.
constexpr double kHeadTopLength = 0.10;
constexpr double kHandLength = 0.08;
constexpr double kToeLength = 0.04;
// OFFSET values are bone vectors in metres rounded to this (0.1 micrometre) before the scale to
// centimetres, so that float32 noise (<= 6e-8 m below 1 m) shows as -40.000000, not -40.000004
// (bvh.h). 1e-6 m would move a real SMPL-X joint by up to 5e-7 m per bone, which adds up along
// a chain of 7 bones to more than the 2e-6 m the exports agree within.
constexpr double kOffsetQuantumMetres = 1e-7;
// ... except that a bone coordinate within one float32 step (ulp) of the positions it is the
// difference of from a whole micrometre is that micrometre: the default skeleton's 1-cm bones,
// summed into float32 positions near 1.3 m (ulp 1.2e-7 m), come back 1e-7 m off (-5.999990).
// Such a snap moves nothing by more than the positions' own float32 resolution.
constexpr double kSnapQuantumMetres = 1e-6;

// child - parent (one coordinate of float32 rest positions, metres), rounded as above.
double BoneCoordinate(float child, float parent) {
  const double d = double(child) - double(parent);
  const double ulp =
      std::max(double(std::nextafter(std::fabs(child), INFINITY)) - std::fabs(child),
               double(std::nextafter(std::fabs(parent), INFINITY)) - std::fabs(parent));
  const double snapped = std::round(d / kSnapQuantumMetres) * kSnapQuantumMetres;
  if (std::fabs(d - snapped) <= ulp) return snapped;
  return std::round(d / kOffsetQuantumMetres) * kOffsetQuantumMetres;
}

// `a, b, c` in metres, already rounded.
void AppendOffset(std::string* out, const std::string& indent, double a, double b, double c) {
  const auto cm = [](double metres) {
    const double v = metres * kBvhCentimetresPerMetre;
    return v == 0 ? 0.0 : v;  // no "-0.000000"
  };
  char buf[160];
  std::snprintf(buf, sizeof buf, "%sOFFSET %.6f %.6f %.6f\n", indent.c_str(), cm(a), cm(b), cm(c));
  *out += buf;
}

std::vector<std::vector<int>> Children() {
  std::vector<std::vector<int>> ch(kNumBodyJoints);
  for (int j = 1; j < kNumBodyJoints; ++j) ch[BodyParents()[j]].push_back(j);
  return ch;
}

void WriteJoint(const Skeleton& s, const std::vector<std::vector<int>>& children, int j, int depth,
                std::string* out, std::vector<int>* order) {
  const std::string ind(2 * depth, ' ');
  const int p = BodyParents()[j];
  order->push_back(j);
  if (p < 0) {
    *out += "ROOT " + std::string(BodyJointNames()[j]) + "\n{\n";
    *out += "  OFFSET 0.000000 0.000000 0.000000\n";
    *out += "  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n";
  } else {
    *out += ind + "JOINT " + std::string(BodyJointNames()[j]) + "\n" + ind + "{\n";
    AppendOffset(out, ind + "  ", BoneCoordinate(s.rest[3 * j], s.rest[3 * p]),
                 BoneCoordinate(s.rest[3 * j + 1], s.rest[3 * p + 1]),
                 BoneCoordinate(s.rest[3 * j + 2], s.rest[3 * p + 2]));
    *out += ind + "  CHANNELS 3 Zrotation Yrotation Xrotation\n";
  }
  if (children[j].empty()) {
    // Stub along the last bone (or straight up for the head).
    double d[3] = {0, 1, 0};
    double len = kHeadTopLength;
    if (BodyJointNames()[j] != "head") {
      for (int c = 0; c < 3; ++c) d[c] = double(s.rest[3 * j + c]) - s.rest[3 * p + c];
      const double n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      for (double& v : d) v = n > 0 ? v / n : 0;
      len = BodyJointNames()[j].find("wrist") != std::string_view::npos ? kHandLength : kToeLength;
    }
    *out += ind + "  End Site\n" + ind + "  {\n";
    const auto quantum = [](double m) {
      return std::round(m / kOffsetQuantumMetres) * kOffsetQuantumMetres;
    };
    AppendOffset(out, ind + "    ", quantum(d[0] * len), quantum(d[1] * len), quantum(d[2] * len));
    *out += ind + "  }\n";
  }
  for (int c : children[j]) WriteJoint(s, children, c, depth + 1, out, order);
  *out += ind + "}\n";
}

// Nearest equivalent of `a` (degrees) to `prev` by whole turns.
double Unwrap(double a, double prev) { return a - 360.0 * std::round((a - prev) / 360.0); }

}  // namespace

void MatrixToEulerZYX(const float R[9], double zyx[3]) {
  // Rz(a) Ry(b) Rx(c) = [[ca cb, ., .], [sa cb, ., .], [-sb, cb sc, cb cc]].
  const double r00 = R[0], r10 = R[3], r20 = R[6], r21 = R[7], r22 = R[8];
  const double cb = std::sqrt(r00 * r00 + r10 * r10);
  const double b = std::atan2(-r20, cb);
  double a, c;
  if (cb > kGimbalEps) {
    a = std::atan2(r10, r00);
    c = std::atan2(r21, r22);
  } else {  // b = +-90 degrees: only a -+ c is defined; take a = 0, then R = Ry(b) Rx(c).
    a = 0;
    c = std::atan2(-double(R[5]), double(R[4]));
  }
  zyx[0] = a * kRadToDeg;
  zyx[1] = b * kRadToDeg;
  zyx[2] = c * kRadToDeg;
}

std::string BvhText(const Skeleton& skeleton, const Motion& motion) {
  std::string out = "HIERARCHY\n";
  std::vector<int> order;
  WriteJoint(skeleton, Children(), 0, 0, &out, &order);
  const FkResult fk = ForwardKinematics(skeleton, motion);
  out += "MOTION\n";
  out += "Frames: " + std::to_string(motion.frames) + "\n";
  char buf[64];
  std::snprintf(buf, sizeof buf, "Frame Time: %.7f\n", 1.0 / kMotionFps);
  out += buf;
  out.reserve(out.size() + motion.frames * (kNumBodyJoints * 3 + 3) * 12);
  std::vector<double> prev(kNumBodyJoints * 3, 0.0);
  for (int64_t t = 0; t < motion.frames; ++t) {
    const float* root = motion.root(t);
    for (int c = 0; c < 3; ++c) {
      std::snprintf(buf, sizeof buf, "%.6f ",
                    (double(skeleton.rest[c]) + root[c]) * kBvhCentimetresPerMetre);
      out += buf;
    }
    for (size_t k = 0; k < order.size(); ++k) {
      const int j = order[k];
      double e[3];
      MatrixToEulerZYX(&fk.local_rot[(t * kNumBodyJoints + j) * 9], e);
      for (int c = 0; c < 3; ++c) {
        if (t > 0) e[c] = Unwrap(e[c], prev[3 * j + c]);
        prev[3 * j + c] = e[c];
        std::snprintf(buf, sizeof buf, k + 1 == order.size() && c == 2 ? "%.6f" : "%.6f ", e[c]);
        out += buf;
      }
    }
    out += "\n";
  }
  return out;
}

Status WriteBvh(const std::string& path, const Skeleton& skeleton, const Motion& motion) {
  return WriteFileAtomically(path, BvhText(skeleton, motion));
}

}  // namespace lodge::motion
