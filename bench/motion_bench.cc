// Throughput of the motion module on this machine, as multiples of real time (30 fps):
// FK, BVH text, and one rendered video frame (960x540) without encoding.
//   build/bench/motion_bench [frames]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "common/motion/fk.h"
#include "common/motion/rotation.h"
#include "common/motion_export/bvh.h"
#include "common/motion_export/scene.h"

namespace {

using Clock = std::chrono::steady_clock;

lodge::motion::Motion MakeMotion(int64_t frames) {
  using namespace lodge::motion;
  Motion m;
  m.frames = frames;
  m.data.assign(frames * kMotionDims, 0.0f);
  for (int64_t t = 0; t < frames; ++t) {
    float* f = &m.data[t * kMotionDims];
    f[kRootOffset + 1] = 1.28f;
    for (int j = 0; j < kNumBodyJoints; ++j) {
      const float aa[3] = {0.4f * std::sin(0.05f * t + j), 0.3f * std::cos(0.07f * t + 2 * j),
                           0.2f * std::sin(0.03f * t)};
      AxisAngleToRot6d(aa, f + kRotationOffset + 6 * j);
    }
  }
  return m;
}

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

}  // namespace

int main(int argc, char** argv) {
  using namespace lodge::motion;
  const int64_t frames = argc > 1 ? std::atoll(argv[1]) : 3000;
  const Motion m = MakeMotion(frames);
  const double realtime = static_cast<double>(frames) / kMotionFps;

  auto t0 = Clock::now();
  const FkResult fk = ForwardKinematics(DefaultSkeleton(), m);
  auto t1 = Clock::now();
  const std::string bvh = BvhText(DefaultSkeleton(), m);
  auto t2 = Clock::now();
  SceneOptions o;
  SceneRenderer r(o, fk);
  std::vector<uint8_t> rgb(o.width * o.height * 3);
  const int64_t render_frames = std::min<int64_t>(frames, 150);
  for (int64_t t = 0; t < render_frames; ++t) r.RenderFrame(t, rgb.data());
  auto t3 = Clock::now();

  std::printf("frames %lld (%.1f s of dance)\n", static_cast<long long>(frames), realtime);
  std::printf("FK:     %.4f s  = %.0fx real time\n", Seconds(t0, t1), realtime / Seconds(t0, t1));
  std::printf("BVH:    %.4f s  = %.0fx real time (%zu bytes)\n", Seconds(t1, t2),
              realtime / Seconds(t1, t2), bvh.size());
  const double per_frame = Seconds(t2, t3) / render_frames;
  std::printf("render: %.2f ms/frame at %dx%d = %.2fx real time (before encoding)\n",
              1e3 * per_frame, o.width, o.height, (1.0 / kMotionFps) / per_frame);
  return fk.joints.empty() ? 1 : 0;
}
