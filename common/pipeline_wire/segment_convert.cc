#include "common/pipeline_wire/segment_convert.h"

#include <algorithm>
#include <string>

#include "common/transport/tensor_convert.h"

namespace lodge::transport {
namespace {

static_assert(static_cast<int>(diffusion::SamplerKind::kDdim) == v1::SAMPLER_DDIM);
static_assert(static_cast<int>(diffusion::SamplerKind::kDdpm) == v1::SAMPLER_DDPM);
static_assert(static_cast<int>(diffusion::GuidanceSchedule::kConstant) == v1::GUIDANCE_CONSTANT);
static_assert(static_cast<int>(diffusion::GuidanceSchedule::kRamp) == v1::GUIDANCE_RAMP);
static_assert(static_cast<int>(diffusion::GuidanceSchedule::kDdpmClip) == v1::GUIDANCE_DDPM_CLIP);
static_assert(static_cast<int>(random::NoiseGenerator::kPhilox) == v1::NOISE_PHILOX);
static_assert(static_cast<int>(random::NoiseGenerator::kCtrNorm1) == v1::NOISE_CTRNORM1);

constexpr int kMaxFrames = 1 << 16;
constexpr int kMaxChannels = 4096;
// The dense constraint a task expands to (frames x channels floats) is allocated from two
// integers, not from data the message carries, so it is bounded by itself: 16 MiB, against
// 256 x 139 = 35,584 floats for a full-size local window.
constexpr size_t kMaxConstraintFloats = size_t{1} << 22;

Status CheckIndices(const google::protobuf::RepeatedField<int32_t>& v, int limit,
                    const char* what) {
  for (int i = 0; i < v.size(); ++i) {
    if (v[i] < 0 || v[i] >= limit || (i > 0 && v[i] <= v[i - 1])) {
      return InvalidArgumentError(std::string("segment task constraint.") + what +
                                  " must be ascending indices in [0, " + std::to_string(limit) +
                                  ")");
    }
  }
  return OkStatus();
}

}  // namespace

void SamplerOptionsToProto(const diffusion::SamplerOptions& in, v1::SamplerOptions* out) {
  out->set_kind(static_cast<v1::SamplerKind>(static_cast<int>(in.kind)));
  out->set_steps(in.steps);
  out->set_eta(in.eta);
  out->set_guidance_weight(in.guidance_weight);
  out->set_guidance(static_cast<v1::GuidanceSchedule>(static_cast<int>(in.guidance)));
  out->set_soft(in.soft);
  out->set_clip_x0(in.clip_x0);
}

StatusOr<diffusion::SamplerOptions> SamplerOptionsFromProto(const v1::SamplerOptions& in) {
  if (!v1::SamplerKind_IsValid(in.kind()))
    return InvalidArgumentError("sampler.kind " + std::to_string(in.kind()) + " unknown");
  if (!v1::GuidanceSchedule_IsValid(in.guidance())) {
    return InvalidArgumentError("sampler.guidance " + std::to_string(in.guidance()) + " unknown");
  }
  diffusion::SamplerOptions o;
  o.kind = static_cast<diffusion::SamplerKind>(static_cast<int>(in.kind()));
  o.steps = in.steps();
  o.eta = in.eta();
  o.guidance_weight = in.guidance_weight();
  o.guidance = static_cast<diffusion::GuidanceSchedule>(static_cast<int>(in.guidance()));
  o.soft = in.soft();
  o.clip_x0 = in.clip_x0();
  LODGE_RETURN_IF_ERROR(diffusion::ValidateSamplerOptions(o).WithContext("segment task sampler"));
  return o;
}

void NoiseKeyToProto(const random::NoiseKey& in, v1::NoiseKey* out) {
  out->set_generator(static_cast<v1::NoiseGenerator>(static_cast<int>(in.generator)));
  out->set_seed(in.seed);
  out->set_invocation(in.invocation);
  out->set_batch_index(in.batch_index);
  out->set_batch_size(in.batch_size);
}

StatusOr<random::NoiseKey> NoiseKeyFromProto(const v1::NoiseKey& in) {
  if (!v1::NoiseGenerator_IsValid(in.generator())) {
    return InvalidArgumentError("noise.generator " + std::to_string(in.generator()) + " unknown");
  }
  if (in.batch_size() < 1 || in.batch_index() < 0 || in.batch_index() >= in.batch_size()) {
    return InvalidArgumentError("noise key batch_index " + std::to_string(in.batch_index()) +
                                " / batch_size " + std::to_string(in.batch_size()) +
                                " out of range");
  }
  random::NoiseKey k;
  k.generator = static_cast<random::NoiseGenerator>(static_cast<int>(in.generator()));
  k.seed = in.seed();
  k.invocation = in.invocation();
  k.batch_index = in.batch_index();
  k.batch_size = in.batch_size();
  return k;
}

void SegmentJobToProto(const pipeline::SegmentJob& job, int nfeats, v1::SegmentTask* out) {
  out->set_window_index(job.window_index);
  out->set_frames(job.frames);
  out->set_music_dims(job.music_dims);
  out->set_nfeats(nfeats);
  TensorToProto(job.music.data(), {job.frames, job.music_dims}, out->mutable_music());
  const diffusion::Constraint& c = job.constraint;
  v1::Constraint* pc = out->mutable_constraint();
  pc->set_frames(c.frames);
  pc->set_channels(c.channels);
  for (int32_t r : c.mask.hard_rows) pc->add_hard_rows(r);
  for (int32_t r : c.mask.soft_rows) pc->add_soft_rows(r);
  for (int32_t d : c.mask.dims) pc->add_dims(d);
  for (int32_t r : c.mask.pinned_rows) pc->add_pinned_rows(r);
  std::vector<int32_t> rows = c.mask.hard_rows;
  rows.insert(rows.end(), c.mask.soft_rows.begin(), c.mask.soft_rows.end());
  std::sort(rows.begin(), rows.end());
  std::vector<float> values;
  values.reserve(rows.size() * static_cast<size_t>(c.channels));
  for (int32_t r : rows) {
    const float* row = c.value.data() + static_cast<size_t>(r) * static_cast<size_t>(c.channels);
    values.insert(values.end(), row, row + c.channels);
  }
  TensorToProto(values.data(), {static_cast<int64_t>(rows.size()), c.channels},
                pc->mutable_values());
  out->set_genre(job.genre);
  SamplerOptionsToProto(job.sampler, out->mutable_sampler());
  NoiseKeyToProto(job.noise, out->mutable_noise());
}

StatusOr<pipeline::SegmentJob> SegmentJobFromProto(const v1::SegmentTask& task) {
  pipeline::SegmentJob job;
  if (task.frames() < 1 || task.frames() > kMaxFrames || task.music_dims() < 1 ||
      task.music_dims() > kMaxChannels) {
    return InvalidArgumentError("segment task frames " + std::to_string(task.frames()) +
                                " / music_dims " + std::to_string(task.music_dims()) +
                                " out of range");
  }
  job.window_index = task.window_index();
  job.frames = task.frames();
  job.music_dims = task.music_dims();
  LODGE_ASSIGN_OR_RETURN(
      job.music, TensorFromProto(task.music(), {job.frames, job.music_dims}, "segment task music"));
  const v1::Constraint& pc = task.constraint();
  diffusion::Constraint& c = job.constraint;
  if (pc.frames() != job.frames || pc.channels() < 1 || pc.channels() > kMaxChannels) {
    return InvalidArgumentError("segment task constraint is " + std::to_string(pc.frames()) +
                                " x " + std::to_string(pc.channels()) + " for a window of " +
                                std::to_string(job.frames) + " frames");
  }
  if (static_cast<size_t>(pc.frames()) * static_cast<size_t>(pc.channels()) >
      kMaxConstraintFloats) {
    return InvalidArgumentError("segment task constraint of " + std::to_string(pc.frames()) +
                                " x " + std::to_string(pc.channels()) + " exceeds " +
                                std::to_string(kMaxConstraintFloats) + " values");
  }
  c.frames = pc.frames();
  c.channels = pc.channels();
  LODGE_RETURN_IF_ERROR(CheckIndices(pc.hard_rows(), c.frames, "hard_rows"));
  LODGE_RETURN_IF_ERROR(CheckIndices(pc.soft_rows(), c.frames, "soft_rows"));
  LODGE_RETURN_IF_ERROR(CheckIndices(pc.dims(), c.channels, "dims"));
  LODGE_RETURN_IF_ERROR(CheckIndices(pc.pinned_rows(), c.frames, "pinned_rows"));
  c.mask.hard_rows.assign(pc.hard_rows().begin(), pc.hard_rows().end());
  c.mask.soft_rows.assign(pc.soft_rows().begin(), pc.soft_rows().end());
  c.mask.dims.assign(pc.dims().begin(), pc.dims().end());
  c.mask.pinned_rows.assign(pc.pinned_rows().begin(), pc.pinned_rows().end());
  std::vector<int32_t> rows = c.mask.hard_rows;
  rows.insert(rows.end(), c.mask.soft_rows.begin(), c.mask.soft_rows.end());
  std::sort(rows.begin(), rows.end());
  LODGE_ASSIGN_OR_RETURN(
      std::vector<float> values,
      TensorFromProto(pc.values(), {static_cast<int64_t>(rows.size()), c.channels},
                      "segment task constraint.values"));
  c.value.assign(static_cast<size_t>(c.frames) * static_cast<size_t>(c.channels), 0.0f);
  for (size_t k = 0; k < rows.size(); ++k) {
    std::copy_n(values.data() + k * static_cast<size_t>(c.channels), c.channels,
                c.value.data() + static_cast<size_t>(rows[k]) * static_cast<size_t>(c.channels));
  }
  LODGE_RETURN_IF_ERROR(diffusion::ValidateConstraint(c, "segment task constraint"));
  job.genre = task.genre();
  LODGE_ASSIGN_OR_RETURN(job.sampler, SamplerOptionsFromProto(task.sampler()));
  LODGE_ASSIGN_OR_RETURN(job.noise, NoiseKeyFromProto(task.noise()));
  return job;
}

void SegmentResultToProto(const pipeline::SegmentResult& result, int nfeats, v1::Tensor* motion,
                          v1::Tensor* normalized) {
  TensorToProto(result.motion.data(), {result.frames, nfeats}, motion);
  if (normalized != nullptr && !result.normalized.empty()) {
    TensorToProto(result.normalized.data(), {result.frames, nfeats}, normalized);
  }
}

StatusOr<pipeline::SegmentResult> SegmentResultFromProto(const v1::Tensor& motion, int window_index,
                                                         int frames, int nfeats) {
  pipeline::SegmentResult r;
  r.window_index = window_index;
  r.frames = frames;
  LODGE_ASSIGN_OR_RETURN(r.motion,
                         TensorFromProto(motion, {frames, nfeats},
                                         "motion of window " + std::to_string(window_index)));
  return r;
}

}  // namespace lodge::transport
