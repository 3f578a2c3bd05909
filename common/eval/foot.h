// Foot-contact metrics: EDGE's Physical Foot Contact score (EDGE eval/eval_pfc.py; spec
// features-metrics.md §3.7) and LODGE's foot-skating ratio (LODGE metric/foot_skating.py).
//
// PfcScore(joints z up, (S, J >= 12, 3), DT = 1/30): root velocity and acceleration by finite
//   differences / DT, a_z clamped at 0, alpha = |a| / max|a|; horizontal (x, y) displacement
//   per frame of the feet 7, 10 (left) and 8, 11 (right), not divided by DT; score =
//   mean_t(min(u7, u10) min(u8, u11) alpha). The dataset PFC is 10000 x the mean score.
//   float32 like numpy on float32 joints, the products and the mean in float64. A root that
//   never accelerates divides by zero as upstream (NaN).
// FootSkating(joints y up, (T, J >= 12, 3)): the joints are lifted so the lower toe of frame 0
//   (the mean of both when they are within 2 cm) is at height 0 (set_on_ground_139, ground 0);
//   a foot is in contact at frames where its ankle is <= 0.08 m and its toe <= 0.05 m; its
//   per-frame displacement (x, z) of ankle and toe (0 at the last frame) counts as sliding when
//   |mean(dx, dz)| > 0.01 for either joint in a contact frame; ratio = sliding frames / contact
//   frames per foot (NaN or inf with no contact frame, as upstream's torch division). LODGE
//   reports (mean left + mean right) / 2 over the sequences.
//
// Thread safety: pure functions.
#ifndef LODGE_COMMON_EVAL_FOOT_H_
#define LODGE_COMMON_EVAL_FOOT_H_

#include "common/eval/joints.h"

namespace lodge::eval {

inline constexpr double kPfcDt = 1.0 / 30.0;    // eval_pfc.py DT
inline constexpr double kPfcScale = 10000.0;    // eval_pfc.py: np.mean(scores) * 10000
inline constexpr float kAnkleContactM = 0.08f;  // foot_skating.py ground + 0.08
inline constexpr float kToeContactM = 0.05f;    // foot_skating.py ground + 0.05
inline constexpr float kSlideM = 0.01f;         // foot_skating.py > 0.01 per frame
inline constexpr float kToeLevelM = 0.02f;      // set_on_ground_139: |l - r| < 0.02

// Per-sequence score (not yet x 10000). REQUIRES: frames >= 3, joints >= 12.
double PfcScore(const Joints& joints_zup);

struct FootSkatingResult {
  double left = 0;
  double right = 0;
};
// REQUIRES: frames >= 1, joints >= 12.
FootSkatingResult FootSkating(const Joints& joints_yup);

}  // namespace lodge::eval

#endif  // LODGE_COMMON_EVAL_FOOT_H_
