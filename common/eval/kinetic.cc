#include "common/eval/kinetic.h"

#include <cmath>

#include "common/base/check.h"

namespace lodge::eval {

std::vector<float> KineticFeatures(const Joints& joints) {
  const int64_t T = joints.frames;
  const int J = joints.joints;
  LODGE_CHECK(T >= 2, "KineticFeatures needs at least 2 frames");
  // numpy: float32 array / python float divides by float32(ft).
  const float ft32 = static_cast<float>(kKineticFrameTime);
  std::vector<float> out(3 * static_cast<size_t>(J));
  for (int j = 0; j < J; ++j) {
    double sum_h = 0, sum_v = 0, sum_e = 0;
    for (int64_t i = 1; i < T; ++i) {
      double v[3] = {0, 0, 0};
      int n = 0;
      double a[3] = {0, 0, 0};
      int na = 0;
      for (int k = -kKineticWindow; k <= kKineticWindow; ++k) {
        const int64_t f = i + k;
        if (f - 1 < 0 || f >= T) continue;
        const float* p = joints.at(f, j);
        const float* q = joints.at(f - 1, j);
        for (int c = 0; c < 3; ++c) v[c] += static_cast<double>(p[c] - q[c]);
        ++n;
        if (f + 1 >= T) continue;
        const float* r = joints.at(f + 1, j);
        for (int c = 0; c < 3; ++c) {
          const float v2 = (r[c] - p[c]) / ft32;
          const float v1 = p[c] - q[c] / ft32;  // upstream precedence quirk
          a[c] += static_cast<double>((v2 - v1) / ft32);
        }
        ++na;
      }
      const double scale = n * kKineticFrameTime;
      const double hx = v[0] / scale, hz = v[2] / scale, vy = v[1] / scale;
      const double h = std::sqrt(hx * hx + hz * hz);
      const double vv = std::sqrt(vy * vy);
      sum_h += h * h;
      sum_v += vv * vv;
      if (na > 0) {
        const double ax = a[0] / na, ay = a[1] / na, az = a[2] / na;
        sum_e += std::sqrt(ax * ax + ay * ay + az * az);
      }
    }
    const double denom = static_cast<double>(T) - 1.0;
    out[3 * j + 0] = static_cast<float>(sum_h / denom);
    out[3 * j + 1] = static_cast<float>(sum_v / denom);
    out[3 * j + 2] = static_cast<float>(sum_e / denom);
  }
  return out;
}

}  // namespace lodge::eval
