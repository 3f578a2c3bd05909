// Rotation conversions of pytorch3d 0.3.0 (`pytorch3d/transforms/rotation_conversions.py` at tag
// v0.3.0, byte-identical to 0.4.0), in float32, reproducing the official LODGE numbers.
//
// Conventions (spec §3.2; ../shared/golden/fk/README.md "Conventions"):
//   - matrices are row-major float[9], acting on column vectors (v' = R v);
//   - 6D = the first two ROWS of R: [R00 R01 R02 R10 R11 R12]; 6D -> matrix is Gram-Schmidt on
//     a1 = d[0:3], a2 = d[3:6] with the rows (b1, b2, b3 = b1 x b2);
//   - quaternions are (w, x, y, z); MatrixToQuaternion is the OLD (0.3.0/0.4.0) algorithm
//     (w >= 0, not renormalised, badly conditioned near 0 and pi - that is the official math);
//   - axis-angle = angle * unit axis, right-handed.
//
// Exactness: 6D -> matrix and matrix -> quaternion follow the evaluation order and the fused
// multiply-adds of torch 1.13's CPU kernels (golden/fk/README.md, item 7) and are bit-exact
// against golden/fk/rotmat_6d.npy and quat.npy; the transcendental steps (atan2, sin, cos)
// use the C library and differ from torch's SLEEF by an ulp now and then (<= 1e-6).
// This file is compiled with -ffp-contract=off so that only the explicit std::fma calls fuse.
//
// Where LODGE uses these (spec §3.2): the global and local outputs (Rot6dRoundTrip on the
// unnormalized 6D), the Mirror (6D -> axis-angle -> 6D on normalized numbers), and the FK
// (Rot6dToAxisAngle, then fk.h's Rodrigues).
//
// Thread safety: pure functions, no state.
#ifndef LODGE_COMMON_MOTION_ROTATION_H_
#define LODGE_COMMON_MOTION_ROTATION_H_

#include <cstdint>

namespace lodge::motion {

// pytorch3d rotation_6d_to_matrix: rows (b1, b2, b3), row-major R.
void Rot6dToMatrix(const float d[6], float R[9]);
// pytorch3d matrix_to_rotation_6d: the first two rows.
void MatrixToRot6d(const float R[9], float d[6]);
// pytorch3d 0.3.0 matrix_to_quaternion (wxyz).
void MatrixToQuaternion(const float R[9], float q[4]);
// pytorch3d quaternion_to_axis_angle (series 0.5 - angle^2/48 below |angle| 1e-6).
void QuaternionToAxisAngle(const float q[4], float aa[3]);
// pytorch3d axis_angle_to_quaternion (same series).
void AxisAngleToQuaternion(const float aa[3], float q[4]);
// pytorch3d quaternion_to_matrix (two_s = 2 / |q|^2).
void QuaternionToMatrix(const float q[4], float R[9]);
// LODGE ax_from_6v: 6D -> matrix -> quaternion -> axis-angle.
void Rot6dToAxisAngle(const float d[6], float aa[3]);
// LODGE ax_to_6v: axis-angle -> quaternion -> matrix -> 6D.
void AxisAngleToRot6d(const float aa[3], float d[6]);
// In place, n consecutive 6D rotations (6n floats): AxisAngleToRot6d(Rot6dToAxisAngle(d)),
// the round trip the official render_sample applies to every output (and the Mirror uses).
void Rot6dRoundTrip(float* d, int64_t n);

}  // namespace lodge::motion

#endif  // LODGE_COMMON_MOTION_ROTATION_H_
