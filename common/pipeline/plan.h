// The song plan: how a song of T feature frames is cut into global windows (N frames of music,
// one global sample of `global_sample_len` frames each) and local windows (n frames, one segment
// job each), in either compatibility mode. Sizes come from the bundle (bundle::PipelineConfig),
// never from constants here. Spec §1.4-1.5 and §1.8.
//
// Official (`--compat official`, infer_lodge.py): local_num = T // n, the song is truncated to
// local_num*n frames; global_num = ceil(local_num / (N/n)), flag = local_num % (N/n); global
// window g takes music F[g*N : (g+1)*N] or, if that does not fit, the last N frames F[-N:];
// local window i takes music reshape(music_g, (-1, n))[i] (the tail-window offset quirk: with
// flag != 0 the last `flag` windows get music 256*(4 - flag) frames early); songs with fewer
// than N frames are rejected (FailedPrecondition). Output: local_num*n frames.
//
// Improved (default): the song is padded to a multiple of n (Tp = ceil(T/n)*n) by repeating it
// from its start; local window i always gets the aligned music F[i*n : (i+1)*n]; a song shorter
// than N is padded (same rule) to N for the global stage; the last global window overlaps as
// in the official code when it does not fit (key rows stay time-aligned); output: T frames.
// Songs need T >= n. Root x/z is made continuous across windows by Stitch().
//
// Thread safety: value types.
#ifndef LODGE_COMMON_PIPELINE_PLAN_H_
#define LODGE_COMMON_PIPELINE_PLAN_H_

#include <cstdint>
#include <string>
#include <vector>

#include "common/base/status.h"
#include "common/bundle/bundle.h"

namespace lodge::pipeline {

enum class CompatMode : int {
  kImproved = 0,  // default
  kOfficial = 1,  // the released code, quirks included
};
StatusOr<CompatMode> ParseCompatMode(const std::string& text, const std::string& flag);
const char* CompatModeName(CompatMode mode);  // "improved" | "official"

struct GlobalWindow {
  int64_t music_begin = 0;  // first frame of the (padded) song fed to this window (N frames)
};

struct LocalWindow {
  int index = 0;             // i, also the row in the official batched local call
  int global_window = 0;     // g whose sample provides the key rows
  int slot = 0;              // k: position among the local windows taken from g
  int64_t music_begin = 0;   // first frame of the (padded) song fed to this window (n frames)
  int64_t output_begin = 0;  // first song frame this window covers in the output
};

struct SongPlan {
  CompatMode mode = CompatMode::kImproved;
  bundle::PipelineConfig layout;
  int64_t song_frames = 0;  // T as given
  int64_t padded_frames =
      0;  // frames of the music array the windows index (after truncation or padding)
  int64_t output_frames = 0;  // rows of the stitched motion
  int local_num = 0;
  int global_num = 0;
  int flag = 0;  // local_num % (N/n): local windows taken from the last, overlapping, global window
  std::vector<GlobalWindow> global_windows;
  std::vector<LocalWindow> local_windows;

  int locals_per_global() const { return layout.global_window / layout.local_window; }
};

// InvalidArgument for an inconsistent layout; FailedPrecondition (naming the frame counts) for a
// song too short for the mode.
StatusOr<SongPlan> PlanSong(int64_t song_frames, const bundle::PipelineConfig& layout,
                            CompatMode mode);

// The music array the plan's windows index: features (T, dims) truncated (official) or padded
// by repetition (improved) to max(padded_frames, N) rows. Row-major.
std::vector<float> PlanMusic(const SongPlan& plan, const float* features, int dims);

}  // namespace lodge::pipeline

#endif  // LODGE_COMMON_PIPELINE_PLAN_H_
