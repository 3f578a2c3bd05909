// The LODGE motion array and its validation.
//
// Layout (spec §3.1): (T, 139) float32 row-major per frame =
//   [contact 4 (left_ankle, right_ankle, left_foot, right_foot; 0/1) | root x, y, z 3
//    (metres, y up) | 22 body joints x 6D 132 (pytorch3d rows, see rotation.h)],
// 30 frames per second. Files are .npy of shape (T, 139), or (1, T, 139) as the official
// code sometimes saves; float64 is accepted and converted.
//
// Thread safety: Motion is a value type.
#ifndef LODGE_COMMON_MOTION_MOTION_H_
#define LODGE_COMMON_MOTION_MOTION_H_

#include <cstdint>
#include <string>
#include <vector>

#include "common/base/status.h"

namespace lodge::motion {

inline constexpr int kMotionDims = 139;    // spec §3.1
inline constexpr int kContactDims = 4;     // dims 0..3
inline constexpr int kRootOffset = 4;      // dims 4..6
inline constexpr int kRotationOffset = 7;  // dims 7..138
inline constexpr int kMotionFps = 30;      // spec §1.3 / bundle pipeline.fps
// Joints whose contact flags are dims 0..3 (spec §3.1).
inline constexpr int kContactJoints[kContactDims] = {7, 8, 10, 11};

struct Motion {
  int64_t frames = 0;
  std::vector<float> data;  // frames * kMotionDims

  const float* frame(int64_t t) const { return data.data() + t * kMotionDims; }
  const float* contacts(int64_t t) const { return frame(t); }
  const float* root(int64_t t) const { return frame(t) + kRootOffset; }
  const float* rot6d(int64_t t, int joint) const { return frame(t) + kRotationOffset + 6 * joint; }
};

// Checks a (frames, 139) array: frames > 0 and every value finite (a NaN/Inf names the
// frame, the dim and what it is). `what` names the source in messages.
Status ValidateMotion(const float* data, int64_t frames, const std::string& what);
// Copies and validates.
StatusOr<Motion> MotionFromArray(const float* data, int64_t frames, const std::string& what);
// Reads a motion .npy file (see the file comment); errors name the path and the shape.
StatusOr<Motion> LoadMotionNpy(const std::string& path);

}  // namespace lodge::motion

#endif  // LODGE_COMMON_MOTION_MOTION_H_
