#include "common/eval/foot.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "common/base/check.h"

namespace lodge::eval {

double PfcScore(const Joints& j) {
  LODGE_CHECK(j.frames >= 3 && j.joints >= 12, "PfcScore: shape");
  const int64_t S = j.frames;
  const float dt = static_cast<float>(kPfcDt);  // float32 array / python float
  std::vector<float> vel((S - 1) * 3);
  for (int64_t t = 0; t + 1 < S; ++t)
    for (int c = 0; c < 3; ++c) vel[t * 3 + c] = (j.at(t + 1, 0)[c] - j.at(t, 0)[c]) / dt;
  std::vector<float> acc(S - 2);
  float max_acc = 0;
  for (int64_t t = 0; t + 2 < S; ++t) {
    float a[3];
    for (int c = 0; c < 3; ++c) a[c] = (vel[(t + 1) * 3 + c] - vel[t * 3 + c]) / dt;
    a[2] = std::max(a[2], 0.0f);
    acc[t] = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    max_acc = t == 0 ? acc[t] : std::max(max_acc, acc[t]);
  }
  const int feet[4] = {kLAnkle, kLToes, kRAnkle, kRToes};
  std::vector<double> loss(S - 2);
  for (int64_t t = 0; t + 2 < S; ++t) {
    float u[4];
    for (int k = 0; k < 4; ++k) {
      const float dx = j.at(t + 2, feet[k])[0] - j.at(t + 1, feet[k])[0];
      const float dy = j.at(t + 2, feet[k])[1] - j.at(t + 1, feet[k])[1];
      u[k] = std::sqrt(dx * dx + dy * dy);
    }
    const double left = std::min(u[0], u[1]);
    const double right = std::min(u[2], u[3]);
    loss[t] = left * right * static_cast<double>(acc[t] / max_acc);
  }
  double sum = 0;
  for (double l : loss) sum += l;
  return sum / static_cast<double>(loss.size());
}

FootSkatingResult FootSkating(const Joints& j) {
  LODGE_CHECK(j.frames >= 1 && j.joints >= 12, "FootSkating: shape");
  const float l_toe = j.at(0, kLToes)[1], r_toe = j.at(0, kRToes)[1];
  const float height =
      std::abs(l_toe - r_toe) < kToeLevelM ? (l_toe + r_toe) / 2 : std::min(l_toe, r_toe);
  auto y = [&](int64_t t, int joint) { return j.at(t, joint)[1] - height; };
  auto slides = [&](int64_t t, int joint) {
    if (t + 1 >= j.frames) return false;  // pred_vel[-1] = 0
    const float dx = j.at(t + 1, joint)[0] - j.at(t, joint)[0];
    const float dz = j.at(t + 1, joint)[2] - j.at(t, joint)[2];
    return std::abs((dx + dz) / 2) > kSlideM;
  };
  auto ratio = [&](int ankle, int toe) {
    int64_t contact = 0, sliding = 0;
    for (int64_t t = 0; t < j.frames; ++t) {
      if (!(y(t, ankle) <= kAnkleContactM && y(t, toe) <= kToeContactM)) continue;
      ++contact;
      if (slides(t, ankle) || slides(t, toe)) ++sliding;
    }
    return static_cast<double>(sliding) / static_cast<double>(contact);
  };
  return {ratio(kLAnkle, kLToes), ratio(kRAnkle, kRToes)};
}

}  // namespace lodge::eval
