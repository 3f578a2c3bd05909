#include "common/pipeline_wire/global_convert.h"

#include <string>

#include "common/pipeline_wire/segment_convert.h"
#include "common/transport/tensor_convert.h"

namespace lodge::transport {
namespace {

Status CheckEqual(int64_t got, int64_t want, const char* field) {
  if (got == want) return OkStatus();
  return InvalidArgumentError(std::string("global task ") + field + " is " + std::to_string(got) +
                              ", this worker's model has " + std::to_string(want));
}

}  // namespace

void GlobalWindowJobToProto(const pipeline::GlobalWindowJob& job, int rows, int nfeats,
                            v1::GlobalTask* out) {
  out->set_window_index(job.window_index);
  out->set_frames(job.frames);
  out->set_music_dims(job.music_dims);
  TensorToProto(job.music.data(), {job.frames, job.music_dims}, out->mutable_music());
  out->set_rows(rows);
  out->set_nfeats(nfeats);
  SamplerOptionsToProto(job.sampler, out->mutable_sampler());
  NoiseKeyToProto(job.noise, out->mutable_noise());
}

StatusOr<pipeline::GlobalWindowJob> GlobalWindowJobFromProto(const v1::GlobalTask& task,
                                                             const GlobalTaskLimits& limits) {
  // Sizes first: nothing is allocated from a task that does not fit the model.
  LODGE_RETURN_IF_ERROR(CheckEqual(task.frames(), limits.frames, "frames"));
  LODGE_RETURN_IF_ERROR(CheckEqual(task.music_dims(), limits.music_dims, "music_dims"));
  LODGE_RETURN_IF_ERROR(CheckEqual(task.rows(), limits.rows, "rows"));
  LODGE_RETURN_IF_ERROR(CheckEqual(task.nfeats(), limits.nfeats, "nfeats"));
  if (task.window_index() < 0) return InvalidArgumentError("global task window_index is negative");
  pipeline::GlobalWindowJob job;
  job.window_index = task.window_index();
  job.frames = task.frames();
  job.music_dims = task.music_dims();
  LODGE_ASSIGN_OR_RETURN(
      job.music,
      TensorFromProto(task.music(), {task.frames(), task.music_dims()}, "global task music"));
  LODGE_ASSIGN_OR_RETURN(job.sampler, SamplerOptionsFromProto(task.sampler()));
  LODGE_ASSIGN_OR_RETURN(job.noise, NoiseKeyFromProto(task.noise()));
  return job;
}

}  // namespace lodge::transport
