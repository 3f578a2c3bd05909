#include "common/pipeline/plan.h"

#include <algorithm>
#include <cstring>

namespace lodge::pipeline {

StatusOr<CompatMode> ParseCompatMode(const std::string& text, const std::string& flag) {
  if (text == "improved") return CompatMode::kImproved;
  if (text == "official") return CompatMode::kOfficial;
  return InvalidArgumentError(flag + ": unknown mode '" + text + "' (expected official|improved)");
}

const char* CompatModeName(CompatMode mode) {
  return mode == CompatMode::kOfficial ? "official" : "improved";
}

StatusOr<SongPlan> PlanSong(int64_t song_frames, const bundle::PipelineConfig& layout,
                            CompatMode mode) {
  const int64_t N = layout.global_window, n = layout.local_window;
  if (N <= 0 || n <= 0 || N % n != 0 || layout.primitive_len <= 0 || layout.primitive_len % 2 != 0)
    return InvalidArgumentError("bundle pipeline config: global_window " + std::to_string(N) +
                                " must be a positive multiple of local_window " +
                                std::to_string(n) + " and primitive_len even");
  const int r = static_cast<int>(N / n);
  // 13 chunks = C0 + 3 per local window (infer_lodge.py: scale = 8 * (N/n - 1) rows per window).
  if (layout.global_sample_len != layout.primitive_len * (3 * r + 1))
    return InvalidArgumentError("bundle pipeline config: global_sample_len " +
                                std::to_string(layout.global_sample_len) +
                                " != primitive_len * (3 * N/n + 1)");
  const double fps = layout.fps > 0 ? layout.fps : 30;
  auto seconds = [&](int64_t f) {
    return std::to_string(static_cast<double>(f) / fps).substr(0, 6) + " s";
  };
  SongPlan p;
  p.mode = mode;
  p.layout = layout;
  p.song_frames = song_frames;
  if (mode == CompatMode::kOfficial) {
    if (song_frames < N)
      return FailedPreconditionError(
          "song has " + std::to_string(song_frames) + " feature frames (" + seconds(song_frames) +
          "); --compat official needs at least " + std::to_string(N) + " (" + seconds(N) +
          ", the global window); use --compat improved for shorter songs");
    p.local_num = static_cast<int>(song_frames / n);
    p.padded_frames = p.local_num * n;
    p.output_frames = p.padded_frames;
  } else {
    if (song_frames < n)
      return FailedPreconditionError("song has " + std::to_string(song_frames) +
                                     " feature frames (" + seconds(song_frames) +
                                     "); at least one local window of " + std::to_string(n) +
                                     " frames (" + seconds(n) + ") is needed");
    p.local_num = static_cast<int>((song_frames + n - 1) / n);
    p.padded_frames = p.local_num * n;
    p.output_frames = song_frames;
  }
  p.global_num = (p.local_num + r - 1) / r;
  p.flag = p.local_num % r;
  const int64_t music_rows = std::max<int64_t>(p.padded_frames, N);
  for (int g = 0; g < p.global_num; ++g) {
    // The last window takes the last N frames when a full window does not fit (infer_lodge.py).
    const int64_t begin = (g + 1) * N > music_rows ? music_rows - N : g * N;
    p.global_windows.push_back({begin});
  }
  for (int i = 0; i < p.local_num; ++i) {
    LocalWindow w;
    w.index = i;
    w.global_window = i / r;
    const bool tail = p.flag != 0 && p.global_num >= 2 && w.global_window == p.global_num - 1;
    // In the overlapping last window, local j sits at slot r - flag + j of its timeline.
    w.slot = tail ? r - p.flag + i % r : i % r;
    w.output_begin = int64_t{i} * n;
    if (mode == CompatMode::kOfficial) {
      // music_g.reshape(-1, n, 35)[i]: window g's music at offset (i % r) * n (the tail quirk).
      w.music_begin =
          p.global_windows[static_cast<size_t>(w.global_window)].music_begin + int64_t{i % r} * n;
    } else {
      w.music_begin = int64_t{i} * n;
    }
    p.local_windows.push_back(w);
  }
  return p;
}

std::vector<float> PlanMusic(const SongPlan& plan, const float* features, int dims) {
  const int64_t rows = std::max<int64_t>(plan.padded_frames, plan.layout.global_window);
  std::vector<float> m(static_cast<size_t>(rows) * dims);
  for (int64_t r = 0; r < rows; ++r) {
    // Improved mode pads by repeating the song from its start; official rows are never padded
    // (official songs have >= N frames, and padded_frames <= song_frames).
    const int64_t src = r % plan.song_frames;
    std::memcpy(m.data() + r * dims, features + src * dims,
                sizeof(float) * static_cast<size_t>(dims));
  }
  return m;
}

}  // namespace lodge::pipeline
