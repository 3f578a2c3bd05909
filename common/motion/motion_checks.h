// Plausibility checks of a valid (finite) motion, for the tools that export or render one:
// what is legal as numbers but cannot be a dance, and would otherwise render as a crumpled
// figure without a word (issue #15).
//
//   - an all-zero motion (every one of the T x 139 values is 0: every 6D rotation is the zero
//     pair, Gram-Schmidt divides by zero);
//   - degenerate 6D rotations: a zero vector (|a1| or |a2| < kMinVectorNorm) or a parallel pair
//     (sin of their angle < kMinSine): the rotation is undefined or ill-conditioned;
//   - absurd root positions: |x| or |z| > kMaxHorizontalMetres, or |y| > kMaxHeightMetres.
//
// Each kind gives at most one line, with the count and the first frame; the caller logs them
// as warnings (once each). No check fails the export: the numbers are still written.
//
// Thread safety: pure function.
#ifndef LODGE_COMMON_MOTION_MOTION_CHECKS_H_
#define LODGE_COMMON_MOTION_MOTION_CHECKS_H_

#include <string>
#include <vector>

#include "common/motion/motion.h"

namespace lodge::motion {

inline constexpr float kMinVectorNorm = 1e-6f;
inline constexpr float kMinSine = 1e-4f;
// A dance floor: LODGE's training data (FineDance) stays within a few metres of the origin.
inline constexpr float kMaxHorizontalMetres = 100.0f;
inline constexpr float kMaxHeightMetres = 10.0f;

// `what` names the motion in the messages ("out/song.npy: ...").
std::vector<std::string> MotionWarnings(const Motion& motion, const std::string& what);

}  // namespace lodge::motion

#endif  // LODGE_COMMON_MOTION_MOTION_CHECKS_H_
