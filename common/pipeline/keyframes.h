// User keyframes: poses pinned at chosen song frames, entered into the local constraints like
// the hard cues d_h (normalized with clip, masked on contact + rotation dims 0-3, 7-138, pasted
// after every non-final step) and additionally pasted into the window's returned sample, so the
// pinned frame holds the pose in the output (up to the unnormalize + 6D round trip). Root
// translation is never pinned (the official mask leaves dims 4-6 free).
//
// File format (JSON):
//   {"keyframes": [
//      {"frame": 0,     "pose": "rest"},                 // identity rotations, contacts 1
//      {"time": 12.5,   "pose": [139 numbers]},          // official (unnormalized) layout
//      {"frame": 900,   "pose": "dance.npy:42"}]}        // row 42 of a (T, 139) motion .npy
// Exactly one of "frame" (integer, 0-based song frame) or "time" (seconds; frame =
// round(time * fps)). Relative .npy paths are resolved against the JSON file's directory.
// A keyframe replaces whatever constraint its row had (a soft cue becomes a hard row).
//
// Thread safety: value types and pure functions.
#ifndef LODGE_COMMON_PIPELINE_KEYFRAMES_H_
#define LODGE_COMMON_PIPELINE_KEYFRAMES_H_

#include <cstdint>
#include <string>
#include <vector>

#include "common/base/status.h"
#include "common/pipeline/normalizer.h"
#include "common/pipeline/plan.h"
#include "common/pipeline/segment.h"

namespace lodge::pipeline {

struct Keyframe {
  int64_t frame = 0;
  std::vector<float> pose;  // (139,) unnormalized, official layout
  std::string source;       // for messages: "keyframes.json keyframe #2"
};

// The rest pose: contacts 1, root 0, every joint the identity 6D [1 0 0 0 1 0].
std::vector<float> RestPose();

// Parses a keyframe file; InvalidArgument / NotFound naming the file and the keyframe index.
StatusOr<std::vector<Keyframe>> LoadKeyframes(const std::string& path, int fps);
StatusOr<std::vector<Keyframe>> ParseKeyframes(const std::string& json_text,
                                               const std::string& base_dir,
                                               const std::string& name_for_errors, int fps);

// OutOfRange naming the keyframe for a frame outside [0, plan.output_frames) (checked before
// any sampling).
Status ValidateKeyframes(const SongPlan& plan, const std::vector<Keyframe>& keyframes);

// Enters the keyframes into the jobs (one per local window, job i = window i). OutOfRange naming
// the keyframe for a frame outside [0, plan.output_frames).
Status ApplyKeyframes(const SongPlan& plan, const Normalizer& normalizer,
                      const std::vector<Keyframe>& keyframes, std::vector<SegmentJob>& jobs);

}  // namespace lodge::pipeline

#endif  // LODGE_COMMON_PIPELINE_KEYFRAMES_H_
