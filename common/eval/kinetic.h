// Kinetic features (Bailando utils/features/kinetic.py `extract_kinetic_features`, copied by
// LODGE; spec features-metrics.md §3.2): 3 values per joint, [h_j, v_j, e_j] for j = 0..J-1,
// so 72-d for 24 joints, 66-d for LODGE's 22.
//
//   V(i)  = sum_{k in K_i} (p[i+k] - p[i+k-1]) / (|K_i| ft),  K_i = {k in -2..2 : i+k-1 >= 0,
//           i+k <= T-1}, i = 1..T-1;
//   h_j   = sum_i |(V_x, V_z)|^2 / (T-1),  v_j = sum_i V_y^2 / (T-1)       (y up);
//   e_j   = sum_i |A(i)| / (T-1), A(i) = mean over K'_i of [(p[i+k+1]-p[i+k])/ft -
//           (p[i+k] - p[i+k-1]/ft)] / ft — the upstream operator-precedence bug kept, so e_j
//           grows like 3600 |p| and depends on where the joints are (hence the root offsets of
//           joints.h).
// ft = 1/60 s whatever the data's frame rate (the upstream default). Arithmetic follows numpy:
// position differences and the acceleration terms in float32, the window sums, norms and the
// frame sums in float64, the result rounded to float32.
//
// Hand-written: the quirks are the point, no library has them. Thread safety: pure function.
#ifndef LODGE_COMMON_EVAL_KINETIC_H_
#define LODGE_COMMON_EVAL_KINETIC_H_

#include <vector>

#include "common/eval/joints.h"

namespace lodge::eval {

inline constexpr double kKineticFrameTime = 1.0 / 60.0;  // KineticFeatures default frame_time
inline constexpr int kKineticWindow = 2;                 // sliding_window default

// (3 J) float32. REQUIRES: joints.frames >= 2 (callers check; T < 3 leaves e_j at 0).
std::vector<float> KineticFeatures(const Joints& joints);

}  // namespace lodge::eval

#endif  // LODGE_COMMON_EVAL_KINETIC_H_
