// Geometric ("manual", FID_g / fid_m) features (Bailando utils/features/manual_new.py
// `extract_manual_features`, copied by LODGE; spec features-metrics.md §3.3): 32 booleans per
// frame t = 1..T-1, averaged over those T-1 frames (float32).
//
// Joints (T, J, 3), y up, SMPL order, J >= 22 (joints 0..21 are used; `y_min` is the lowest y
// over ALL J joints passed, so 24 and 22 joints can differ). Velocities use a fixed 120 fps;
// the length scales hl/sw/hw come from hard-coded SMPL rest joints (below). `move` ignores its
// 4th joint, as upstream. The per-primitive arithmetic follows numpy 1.24 exactly as the
// reference evaluates it: joint differences, cross and dot products and norms in float32, a
// float32 scalar divided by the python float 1/120 in float64 (numpy 1.x scalar promotion),
// the pseudo-joints zero / y_unit / minus_y_unit (int64 lists) and y_min (float64) in float64,
// thresholds float64. No FMA contraction (-ffp-contract=off), so booleans come out as the
// reference's except for values sitting on a threshold.
//
// Hand-written: the features are the reference's own definitions. Thread safety: pure.
#ifndef LODGE_COMMON_EVAL_GEOMETRIC_H_
#define LODGE_COMMON_EVAL_GEOMETRIC_H_

#include <cstdint>
#include <vector>

#include "common/eval/joints.h"

namespace lodge::eval {

inline constexpr int kGeometricDims = 32;
inline constexpr double kGeometricTimePerFrame = 1.0 / 120.0;  // manual_new time_per_frame

// The 32 per-frame booleans for frames 1..T-1: ((T-1) x 32), row-major, 0/1.
std::vector<uint8_t> GeometricFrameFlags(const Joints& joints);
// Their per-feature means (32) float32. REQUIRES: frames >= 2, joints >= 22.
std::vector<float> GeometricFeatures(const Joints& joints);

}  // namespace lodge::eval

#endif  // LODGE_COMMON_EVAL_GEOMETRIC_H_
