// pytorch3d 0.3.0 rotation conversions in float32 (see rotation.h). Written from the spec
// (§3.2) and the golden README's evaluation-order notes; compiled with -ffp-contract=off.
#include "common/motion/rotation.h"

#include <algorithm>
#include <cmath>

namespace lodge::motion {
namespace {

// F.normalize's eps (clamp_min of the norm) in rotation_6d_to_matrix.
constexpr float kNormalizeEps = 1e-12f;
// pytorch3d quaternion/axis-angle small-angle threshold.
constexpr float kSmallAngle = 1e-6f;

// torch.norm of a 3-vector on the CPU: sqrt(fma(v2, v2, fma(v1, v1, v0*v0))).
inline float Norm3(float v0, float v1, float v2) {
  return std::sqrt(std::fma(v2, v2, std::fma(v1, v1, v0 * v0)));
}

// pytorch3d _sqrt_positive_part.
inline float SqrtPositivePart(float x) { return x > 0.0f ? std::sqrt(x) : 0.0f; }

// pytorch3d _copysign(a, b): flip a where the signs of a and b differ.
inline float CopySignOld(float a, float b) { return ((a < 0.0f) != (b < 0.0f)) ? -a : a; }

// sin(half)/angle with pytorch3d's series for small angles.
inline float SinHalfOverAngle(float half, float angle) {
  if (std::fabs(angle) < kSmallAngle) return 0.5f - (angle * angle) / 48.0f;
  return std::sin(half) / angle;
}

}  // namespace

void Rot6dToMatrix(const float d[6], float R[9]) {
  const float* a1 = d;
  const float* a2 = d + 3;
  const float n1 = std::max(Norm3(a1[0], a1[1], a1[2]), kNormalizeEps);
  const float b1[3] = {a1[0] / n1, a1[1] / n1, a1[2] / n1};
  // (b1 * a2).sum(-1): each product rounded, summed left to right.
  const float p0 = b1[0] * a2[0];
  const float p1 = b1[1] * a2[1];
  const float p2 = b1[2] * a2[2];
  const float dot = (p0 + p1) + p2;
  float u[3];
  for (int i = 0; i < 3; ++i) {
    const float s = dot * b1[i];
    u[i] = a2[i] - s;
  }
  const float n2 = std::max(Norm3(u[0], u[1], u[2]), kNormalizeEps);
  const float b2[3] = {u[0] / n2, u[1] / n2, u[2] / n2};
  // torch.cross on the CPU contracts a*b - c*d into fma(a, b, -(c*d)).
  const float b3[3] = {std::fma(b1[1], b2[2], -(b1[2] * b2[1])),
                       std::fma(b1[2], b2[0], -(b1[0] * b2[2])),
                       std::fma(b1[0], b2[1], -(b1[1] * b2[0]))};
  for (int i = 0; i < 3; ++i) {
    R[i] = b1[i];
    R[3 + i] = b2[i];
    R[6 + i] = b3[i];
  }
}

void MatrixToRot6d(const float R[9], float d[6]) {
  for (int i = 0; i < 6; ++i) d[i] = R[i];
}

void MatrixToQuaternion(const float R[9], float q[4]) {
  const float m00 = R[0], m01 = R[1], m02 = R[2];
  const float m10 = R[3], m11 = R[4], m12 = R[5];
  const float m20 = R[6], m21 = R[7], m22 = R[8];
  // Evaluated left to right as in `1 + m00 + m11 + m22`.
  const float w = 0.5f * SqrtPositivePart(((1.0f + m00) + m11) + m22);
  const float x = 0.5f * SqrtPositivePart(((1.0f + m00) - m11) - m22);
  const float y = 0.5f * SqrtPositivePart(((1.0f - m00) + m11) - m22);
  const float z = 0.5f * SqrtPositivePart(((1.0f - m00) - m11) + m22);
  q[0] = w;
  q[1] = CopySignOld(x, m21 - m12);
  q[2] = CopySignOld(y, m02 - m20);
  q[3] = CopySignOld(z, m10 - m01);
}

void QuaternionToAxisAngle(const float q[4], float aa[3]) {
  const float norm = Norm3(q[1], q[2], q[3]);
  const float half = std::atan2(norm, q[0]);
  const float angle = 2.0f * half;
  const float s = SinHalfOverAngle(half, angle);
  for (int i = 0; i < 3; ++i) aa[i] = q[1 + i] / s;
}

void AxisAngleToQuaternion(const float aa[3], float q[4]) {
  const float angle = Norm3(aa[0], aa[1], aa[2]);
  const float half = 0.5f * angle;
  const float s = SinHalfOverAngle(half, angle);
  q[0] = std::cos(half);
  for (int i = 0; i < 3; ++i) q[1 + i] = aa[i] * s;
}

void QuaternionToMatrix(const float q[4], float R[9]) {
  const float r = q[0], i = q[1], j = q[2], k = q[3];
  const float sq = ((r * r + i * i) + j * j) + k * k;
  const float two_s = 2.0f / sq;
  R[0] = 1.0f - two_s * (j * j + k * k);
  R[1] = two_s * (i * j - k * r);
  R[2] = two_s * (i * k + j * r);
  R[3] = two_s * (i * j + k * r);
  R[4] = 1.0f - two_s * (i * i + k * k);
  R[5] = two_s * (j * k - i * r);
  R[6] = two_s * (i * k - j * r);
  R[7] = two_s * (j * k + i * r);
  R[8] = 1.0f - two_s * (i * i + j * j);
}

void Rot6dToAxisAngle(const float d[6], float aa[3]) {
  float R[9];
  float q[4];
  Rot6dToMatrix(d, R);
  MatrixToQuaternion(R, q);
  QuaternionToAxisAngle(q, aa);
}

void AxisAngleToRot6d(const float aa[3], float d[6]) {
  float q[4];
  float R[9];
  AxisAngleToQuaternion(aa, q);
  QuaternionToMatrix(q, R);
  MatrixToRot6d(R, d);
}

void Rot6dRoundTrip(float* d, int64_t n) {
  for (int64_t r = 0; r < n; ++r) {
    float aa[3];
    Rot6dToAxisAngle(d + 6 * r, aa);
    AxisAngleToRot6d(aa, d + 6 * r);
  }
}

}  // namespace lodge::motion
