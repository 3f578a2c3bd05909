// eval_bench: `lodge eval`'s scoring cost for N motions of 1024 frames (default 1000), in
// memory: FK (default skeleton) + LODGE preprocessing + kinetic/geometric features + PFC +
// foot skating + motion beats per file (parallel over files), then FID_k/FID_g/Div against a
// ground truth of the same size. File reading and music beats are not included (a 1024 x 139
// float32 .npy is 570 KB; the music beats cost a song's onset analysis each).
//
// Usage: eval_bench [--count N] [--threads K]   (K = 0: all cores)
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "common/base/parallel_for.h"
#include "common/eval/beat_align.h"
#include "common/eval/evaluate.h"
#include "common/motion/motion.h"

namespace {

using lodge::eval::LoadedJoints;

// A smooth synthetic dance: each joint's 6D rows are the identity perturbed by slow sines,
// the root sways and bobs.
lodge::motion::Motion MakeMotion(int seed, int64_t frames) {
  lodge::motion::Motion m;
  m.frames = frames;
  m.data.assign(frames * lodge::motion::kMotionDims, 0.0f);
  for (int64_t t = 0; t < frames; ++t) {
    float* f = m.data.data() + t * lodge::motion::kMotionDims;
    const double s = 0.05 * t + seed;
    f[4] = static_cast<float>(0.3 * std::sin(0.7 * s));
    f[5] = static_cast<float>(1.28 + 0.05 * std::sin(2.1 * s));
    f[6] = static_cast<float>(0.3 * std::cos(0.5 * s));
    for (int j = 0; j < 22; ++j) {
      float* r = f + 7 + 6 * j;
      const double a = 0.4 * std::sin(s * (1 + 0.1 * j) + j);
      r[0] = static_cast<float>(std::cos(a));
      r[1] = static_cast<float>(std::sin(a));
      r[2] = 0;
      r[3] = static_cast<float>(-std::sin(a));
      r[4] = static_cast<float>(std::cos(a));
      r[5] = static_cast<float>(0.2 * std::sin(0.3 * s + j));
    }
  }
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  int count = 1000, threads = 0;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--count") == 0) count = std::atoi(argv[i + 1]);
    if (std::strcmp(argv[i], "--threads") == 0) threads = std::atoi(argv[i + 1]);
  }
  constexpr int64_t kFrames = 1024;
  lodge::eval::EvalOptions options;
  options.num_threads = threads;
  std::vector<lodge::motion::Motion> motions;
  for (int i = 0; i < 2 * count; ++i) motions.push_back(MakeMotion(i, kFrames));

  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  std::vector<lodge::eval::SequenceScore> scores(2 * count);
  lodge::Status st = lodge::ParallelFor(2 * count, threads, [&](int i, int /*worker*/) {
    LoadedJoints l;
    l.joints = lodge::eval::JointsFromMotion(options.skeleton, motions[i]);
    l.joints_in_file = 22;
    auto s = lodge::eval::ScoreJoints(l, "synthetic" + std::to_string(i), options, i >= count);
    if (!s.ok()) return s.status();
    scores[i] = std::move(*s);
    return lodge::OkStatus();
  });
  if (!st.ok()) {
    std::fprintf(stderr, "%s\n", st.ToString().c_str());
    return 1;
  }
  const auto t1 = Clock::now();
  std::vector<lodge::eval::SequenceScore> pred(scores.begin(), scores.begin() + count);
  lodge::eval::GtFeatures gt;
  gt.joints = 22;
  gt.kinetic = {count, lodge::eval::kLodgeKineticDims, {}};
  gt.geometric = {count, 32, {}};
  for (int i = count; i < 2 * count; ++i) {
    gt.kinetic.data.insert(gt.kinetic.data.end(), scores[i].kinetic.begin(),
                           scores[i].kinetic.end());
    gt.geometric.data.insert(gt.geometric.data.end(), scores[i].geometric.begin(),
                             scores[i].geometric.end());
  }
  auto summary = lodge::eval::Summarize(pred, gt);
  if (!summary.ok()) {
    std::fprintf(stderr, "%s\n", summary.status().ToString().c_str());
    return 1;
  }
  const auto t2 = Clock::now();
  const double per_file = std::chrono::duration<double>(t1 - t0).count();
  const double set = std::chrono::duration<double>(t2 - t1).count();
  std::printf("eval_bench: %d predicted + %d GT motions x %lld frames, threads %d\n", count, count,
              static_cast<long long>(kFrames), threads);
  std::printf(
      "  per-file scoring (FK, features, PFC, FSR, motion beats; GT features only): %.3f s\n",
      per_file);
  std::printf("  set metrics (FID_k, FID_g, Div x 4): %.3f s  (fid_k %.4g, fid_g %.4g)\n", set,
              summary->fid_k, summary->fid_g);
  std::printf("  total: %.3f s\n", per_file + set);
  return 0;
}
