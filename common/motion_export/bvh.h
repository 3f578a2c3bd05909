// BVH (Biovision Hierarchy) export of a LODGE motion, for Blender and other animation tools.
//
// The file:
//   - HIERARCHY: ROOT pelvis and the 21 other SMPL-X body joints as JOINTs, children in joint
//     index order (names and parents: skeleton.h), one End Site below each leaf (head, wrists,
//     toes: a short stub along the last bone, or up for the head, for display only);
//   - OFFSETs in CENTIMETRES (J_j - J_parent(j) of the skeleton x 100); the root's OFFSET is
//     0 0 0 and its position channels carry the world pelvis J_0 + root translation, in cm;
//   - CHANNELS: root "Xposition Yposition Zposition Zrotation Yrotation Xrotation", the others
//     "Zrotation Yrotation Xrotation": the local rotation is Rz * Ry * Rx (column vectors,
//     degrees), i.e. intrinsic Z then Y then X, exactly the SMPL-X local rotation R_j the FK
//     uses (Rodrigues of the official axis-angle, fk.h); Euler angles are unwrapped across
//     frames (no 360-degree jumps);
//   - axes as in LODGE: y up, x = the body's left at rest, z = forward (Blender's importer
//     default "forward -Z, up Y" applies; import with scale 0.01 for metres);
//   - MOTION: "Frames: T", "Frame Time: 0.0333333" (30 fps, spec §1.3).
// A joint's position in the file = parent world transform x (OFFSET, rotation), which equals
// the FK joint (fk.h) to float rounding (tests/motion/bvh_test.cc re-parses and checks 1e-4 m).
//
// Thread safety: pure functions.
#ifndef LODGE_COMMON_MOTION_EXPORT_BVH_H_
#define LODGE_COMMON_MOTION_EXPORT_BVH_H_

#include <string>

#include "common/base/status.h"
#include "common/motion/fk.h"
#include "common/motion/motion.h"
#include "common/motion/skeleton.h"

namespace lodge::motion {

inline constexpr double kBvhCentimetresPerMetre = 100.0;

// R (row-major, orthonormal) = Rz(z) Ry(y) Rx(x); returns degrees {z, y, x}. At gimbal lock
// (|y| = 90 degrees) z is set to 0.
void MatrixToEulerZYX(const float R[9], double zyx_degrees[3]);

// The whole BVH text for a validated motion. OFFSETs are the rest bone vectors rounded to
// 1e-7 m (then in centimetres, %.6f), which removes float32 noise (-40.000004 -> -40.000000),
// or to 1e-6 m where that is within the positions' float32 step (ulp; the default skeleton's
// whole centimetres: -5.999990 -> -6.000000); either moves a joint by less than 6e-8 m per bone
// and coordinate.
std::string BvhText(const Skeleton& skeleton, const Motion& motion);
// Writes it atomically; errors name the path.
Status WriteBvh(const std::string& path, const Skeleton& skeleton, const Motion& motion);

}  // namespace lodge::motion

#endif  // LODGE_COMMON_MOTION_EXPORT_BVH_H_
