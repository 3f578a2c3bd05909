// The job record <song>.json: one documented, versioned description of a finished job
// (docs/job-record.md), written next to <song>.npy by `lodge generate`, by the coordinator
// (into <output-dir>/<job>/) and by `lodge get`. JobRecordJson is the one writer;
// AmendJobRecord rewrites the two sections that belong to a copy rather than to the job.
//
//   sections  what the job is (equal for one job, whichever path made it): format,
//             format_version, lodge_version, song, motion, model, warning, options, plan,
//             numerics; and two that describe one copy: "outputs" (the files written next to
//             the motion) and "run" (which program, job id, input paths, threads, timings).
//
// `lodge generate` takes the record its in-process coordinator wrote and amends "outputs" and
// "run"; `lodge get` takes the coordinator's record (FetchReply.record_json) and amends
// "outputs". So the two write the same file for the same job apart from "run".
//
// Thread safety: pure functions.
#ifndef LODGE_COMMON_PIPELINE_JOB_RECORD_H_
#define LODGE_COMMON_PIPELINE_JOB_RECORD_H_

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "common/base/status.h"
#include "common/pipeline/generate.h"
#include "common/pipeline/plan.h"

namespace lodge::pipeline {

inline constexpr const char* kJobRecordFormat = "lodge-motion";
inline constexpr int kJobRecordVersion = 2;  // 1: before the record was unified (no "run")

// The plan's sizes, as recorded (and as the coordinator persists them with the job).
struct JobRecordPlan {
  int64_t song_frames = 0;
  int64_t output_frames = 0;
  int local_windows = 0;
  int global_windows = 0;
  int flag = 0;
  static JobRecordPlan Of(const SongPlan& plan);
};

// The files written next to <song>.npy (motion::JobOutputOptions).
struct JobRecordOutputs {
  std::vector<std::string> exports;  // "bvh" | "smplx-npz" | "joints"
  std::string up = "y";              // exports' up axis (motion::UpAxisName)
  bool video = false;
};

// How and where one copy was made; "" / 0 = not known to the writer (JSON null).
struct JobRecordRun {
  std::string by;  // "lodge generate" | "lodge-coordinator"
  std::string job_id;
  std::string source;  // the song or features file given
  std::string model_path;
  std::string keyframes;  // the --keyframes file
  int threads = 0;
  std::vector<std::pair<std::string, double>> timings_s;  // stage name -> seconds
};

struct JobRecord {
  std::string song;  // the file stem: <song>.npy
  int fps = 30;
  std::string model_hash;
  bool untrained = false;
  std::string precision;    // nn::ops::PrecisionName of the networks' GEMMs
  GenerateOptions options;  // what the job ran with (threads / on_progress not recorded)
  int local_steps = 0;      // local sampler steps run (DDPM: the schedule's)
  JobRecordPlan plan;
  std::string numerics;                      // canonical numerics of the global stage (numerics.h)
  std::vector<std::string> window_numerics;  // of the windows' workers
  JobRecordOutputs outputs;
  JobRecordRun run;
};

// The record as JSON text (2-space indent, keys sorted, trailing newline).
std::string JobRecordJson(const JobRecord& record);

// `json` (a record, e.g. FetchReply.record_json) with "outputs" replaced, and "run" too when
// `run` is not null; the same formatting as JobRecordJson. DataLoss naming `what` if the text
// is not a record of kJobRecordVersion.
StatusOr<std::string> AmendJobRecord(const std::string& json, const JobRecordOutputs& outputs,
                                     const JobRecordRun* run, const std::string& what);

}  // namespace lodge::pipeline

#endif  // LODGE_COMMON_PIPELINE_JOB_RECORD_H_
