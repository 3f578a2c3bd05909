// Stitch(): assembling the song from the local windows (declared in segment.h).
#include <algorithm>

#include "common/motion/motion.h"
#include "common/pipeline/segment.h"

namespace lodge::pipeline {

using motion::kMotionDims;
using motion::kRootOffset;

StatusOr<std::vector<float>> Stitch(const SongPlan& plan,
                                    const std::vector<SegmentResult>& results) {
  const int64_t n = plan.layout.local_window;
  std::vector<const SegmentResult*> by_window(static_cast<size_t>(plan.local_num), nullptr);
  for (const SegmentResult& r : results) {
    if (r.window_index < 0 || r.window_index >= plan.local_num)
      return InvalidArgumentError("stitch: result for window " + std::to_string(r.window_index) +
                                  " outside the plan's " + std::to_string(plan.local_num) +
                                  " windows");
    if (by_window[static_cast<size_t>(r.window_index)] != nullptr)
      return InvalidArgumentError("stitch: window " + std::to_string(r.window_index) +
                                  " given twice");
    if (r.frames != n || r.motion.size() != static_cast<size_t>(n) * kMotionDims)
      return InvalidArgumentError("stitch: window " + std::to_string(r.window_index) + " is not " +
                                  std::to_string(n) + "x139");
    by_window[static_cast<size_t>(r.window_index)] = &r;
  }
  for (int i = 0; i < plan.local_num; ++i)
    if (by_window[static_cast<size_t>(i)] == nullptr)
      return InvalidArgumentError("stitch: window " + std::to_string(i) + " is missing");

  std::vector<float> song(static_cast<size_t>(plan.local_num) * n * kMotionDims);
  for (int i = 0; i < plan.local_num; ++i) {
    const std::vector<float>& m = by_window[static_cast<size_t>(i)]->motion;
    float* dst = song.data() + static_cast<int64_t>(i) * n * kMotionDims;
    std::copy(m.begin(), m.end(), dst);
    if (plan.mode == CompatMode::kImproved && i > 0 && n >= 2) {
      // Continue the root x/z (dims 4, 6) from the previous window: its last position plus its
      // last one-frame step (frames n-1 and n belong to the same global primitive).
      const float* prev_last = dst - kMotionDims;
      const float* prev_before = dst - 2 * kMotionDims;
      for (int d : {kRootOffset, kRootOffset + 2}) {
        const float target = prev_last[d] + (prev_last[d] - prev_before[d]);
        const float offset = target - dst[d];
        for (int64_t f = 0; f < n; ++f) dst[f * kMotionDims + d] += offset;
      }
    }
  }
  song.resize(static_cast<size_t>(plan.output_frames) * kMotionDims);
  return song;
}

}  // namespace lodge::pipeline
