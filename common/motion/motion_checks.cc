#include "common/motion/motion_checks.h"

#include <cmath>
#include <cstdint>

namespace lodge::motion {
namespace {

constexpr int kNumRotations = (kMotionDims - kRotationOffset) / 6;

// Counts the frames where `bad(t)` holds and remembers the first.
struct FrameCount {
  int64_t count = 0;
  int64_t first = -1;
  void Add(int64_t t) {
    if (count++ == 0) first = t;
  }
};

bool Degenerate6d(const float* d) {
  const double a[3] = {d[0], d[1], d[2]}, b[3] = {d[3], d[4], d[5]};
  const double na = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
  const double nb = std::sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
  if (na < kMinVectorNorm || nb < kMinVectorNorm) return true;
  const double cx = a[1] * b[2] - a[2] * b[1], cy = a[2] * b[0] - a[0] * b[2],
               cz = a[0] * b[1] - a[1] * b[0];
  return std::sqrt(cx * cx + cy * cy + cz * cz) < kMinSine * na * nb;
}

std::string FramesText(const FrameCount& c, int64_t frames) {
  return std::to_string(c.count) + " of " + std::to_string(frames) + " frames, first at frame " +
         std::to_string(c.first);
}

}  // namespace

std::vector<std::string> MotionWarnings(const Motion& motion, const std::string& what) {
  std::vector<std::string> out;
  bool all_zero = true;
  for (const float v : motion.data) {
    if (v != 0.0f) {
      all_zero = false;
      break;
    }
  }
  if (all_zero) {
    out.push_back(what +
                  ": the motion is all zeros (no rotation is defined); it will show as a "
                  "collapsed figure. Is this the right file?");
    return out;
  }
  FrameCount degenerate, far;
  for (int64_t t = 0; t < motion.frames; ++t) {
    for (int j = 0; j < kNumRotations; ++j) {
      if (Degenerate6d(motion.rot6d(t, j))) {
        degenerate.Add(t);
        break;
      }
    }
    const float* r = motion.root(t);
    if (std::fabs(r[0]) > kMaxHorizontalMetres || std::fabs(r[2]) > kMaxHorizontalMetres ||
        std::fabs(r[1]) > kMaxHeightMetres) {
      far.Add(t);
    }
  }
  if (degenerate.count > 0) {
    out.push_back(what + ": degenerate 6D rotations (a zero or parallel pair of vectors) in " +
                  FramesText(degenerate, motion.frames) + "; those joints are undefined");
  }
  if (far.count > 0) {
    const float* r = motion.root(far.first);
    out.push_back(what + ": absurd root positions (beyond " +
                  std::to_string(int(kMaxHorizontalMetres)) + " m across or " +
                  std::to_string(int(kMaxHeightMetres)) + " m up) in " +
                  FramesText(far, motion.frames) + " (x, y, z = " + std::to_string(r[0]) + ", " +
                  std::to_string(r[1]) + ", " + std::to_string(r[2]) + " m)");
  }
  return out;
}

}  // namespace lodge::motion
