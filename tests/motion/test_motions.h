// Procedural test motions with known poses (built with the library's own AxisAngleToRot6d,
// whose correctness rotation_test checks against the golden data).
#ifndef LODGE_TESTS_MOTION_TEST_MOTIONS_H_
#define LODGE_TESTS_MOTION_TEST_MOTIONS_H_

#include <cmath>

#include "common/motion/motion.h"
#include "common/motion/rotation.h"
#include "common/motion/skeleton.h"

namespace lodge::motion::testing {

// Frame t: left arm raised straight up (left_shoulder Rz +90), right arm hanging down
// (right_shoulder Rz +90), left knee bent backwards by 90 - 60 cos(t/15) degrees (about x),
// the body turning slowly (pelvis about y) and drifting along x; root height 1.28 m; the
// right foot (standing) has its contact flags on.
inline Motion PosedMotion(int64_t frames) {
  Motion m;
  m.frames = frames;
  m.data.assign(frames * kMotionDims, 0.0f);
  const float half_pi = static_cast<float>(M_PI / 2);
  for (int64_t t = 0; t < frames; ++t) {
    float* f = &m.data[t * kMotionDims];
    f[1] = f[3] = 1.0f;  // right ankle and toe on the floor (contact dims 1, 3)
    f[kRootOffset + 0] = 0.3f * std::sin(t / 20.0f);
    f[kRootOffset + 1] = 1.28f;
    for (int j = 0; j < kNumBodyJoints; ++j) {
      float aa[3] = {0, 0, 0};
      if (j == 0) aa[1] = 0.25f * std::sin(t / 25.0f);
      if (j == 16 || j == 17) aa[2] = half_pi;
      if (j == 4) aa[0] = half_pi - 1.05f * std::cos(t / 15.0f);
      AxisAngleToRot6d(aa, f + kRotationOffset + 6 * j);
    }
  }
  return m;
}

}  // namespace lodge::motion::testing

#endif  // LODGE_TESTS_MOTION_TEST_MOTIONS_H_
