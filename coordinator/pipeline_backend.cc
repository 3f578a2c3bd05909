#include "coordinator/pipeline_backend.h"

#include <nlohmann/json.hpp>

#include "common/base/npy.h"
#include "common/motion/job_outputs.h"
#include "common/pipeline/global_stage.h"
#include "common/pipeline/plan.h"
#include "common/pipeline_wire/job_spec_check.h"
#include "common/pipeline_wire/keyframe_convert.h"
#include "common/pipeline_wire/segment_convert.h"

namespace lodge::coordinator {
namespace {

constexpr int kMotionChannels = 139;  // docs/architecture.md: motion is (T, 139)

StatusOr<std::vector<float>> LoadFeatures(const v1::JobSpec& spec, int64_t* frames, int* dims) {
  NpyArray a;
  if (!spec.features_path().empty()) {
    LODGE_ASSIGN_OR_RETURN(a, ReadNpy(spec.features_path()));
  } else {
    const std::string& b = spec.features_npy();
    LODGE_ASSIGN_OR_RETURN(a, ParseNpy(reinterpret_cast<const uint8_t*>(b.data()), b.size(),
                                       "features of song " + spec.song()));
  }
  if (a.shape.size() != 2 || (a.dtype != NpyDtype::kFloat32 && a.dtype != NpyDtype::kFloat64)) {
    return InvalidArgumentError("features of song " + spec.song() + ": expected a (T, 35) float array, got " +
                                a.ShapeString());
  }
  *frames = a.shape[0];
  *dims = static_cast<int>(a.shape[1]);
  return a.ToFloat();
}

}  // namespace

StatusOr<pipeline::GenerateOptions> GenerateOptionsFromSpec(const v1::JobSpec& spec,
                                                            const pipeline::LodgeModel& model) {
  pipeline::GenerateOptions o;
  if (!spec.compat().empty()) {
    LODGE_ASSIGN_OR_RETURN(o.mode, pipeline::ParseCompatMode(spec.compat(), "job compat"));
  }
  if (!v1::NoiseGenerator_IsValid(spec.noise())) return InvalidArgumentError("job noise generator unknown");
  o.generator = static_cast<random::NoiseGenerator>(static_cast<int>(spec.noise()));
  o.seed = spec.seed();
  o.genre = spec.genre();
  if (o.genre < 0 || o.genre >= model.config().local.num_genres) {
    return InvalidArgumentError("job genre " + std::to_string(o.genre) + " outside [0, " +
                                std::to_string(model.config().local.num_genres) + ")");
  }
  if (spec.has_sampler()) {
    LODGE_ASSIGN_OR_RETURN(o.local_sampler, transport::SamplerOptionsFromProto(spec.sampler()));
  } else {
    o.local_sampler = pipeline::DefaultLocalSamplerOptions();
  }
  if (spec.global_steps() < 0) return InvalidArgumentError("job global_steps must be >= 0");
  if (spec.global_steps() > 0) o.global_sampler.steps = spec.global_steps();
  LODGE_ASSIGN_OR_RETURN(o.keyframes, transport::KeyframesFromProto(spec.keyframes()));
  return o;
}

StatusOr<std::unique_ptr<PipelineBackend>> PipelineBackend::Load(const std::string& bundle_path, int threads) {
  LODGE_ASSIGN_OR_RETURN(std::shared_ptr<const pipeline::LodgeModel> model, pipeline::LodgeModel::Load(bundle_path));
  return std::make_unique<PipelineBackend>(std::move(model), threads);
}

Status PipelineBackend::ValidateSpec(const v1::JobSpec& spec) const {
  LODGE_RETURN_IF_ERROR(GenerateOptionsFromSpec(spec, *model_).status());
  if (spec.features_npy().empty()) return OkStatus();  // a shared path: checked when planned
  return transport::CheckJobSpecFeatures(spec, spec.features_npy(), model_->config().pipeline,
                                         model_->config().global.cond_dim,
                                         "features of song " + spec.song());
}

StatusOr<PlannedJob> PipelineBackend::Plan(const v1::JobSpec& spec) const {
  const pipeline::LodgeModel& model = *model_;
  LODGE_ASSIGN_OR_RETURN(pipeline::GenerateOptions o, GenerateOptionsFromSpec(spec, model));
  o.threads = threads_;
  int64_t frames = 0;
  int dims = 0;
  LODGE_ASSIGN_OR_RETURN(std::vector<float> features, LoadFeatures(spec, &frames, &dims));
  LODGE_RETURN_IF_ERROR(pipeline::ValidateFeatures(features.data(), frames, dims, model.config().global.cond_dim)
                            .WithContext("song " + spec.song()));
  // The stages of pipeline::Generate up to the local stage, with the same options.
  LODGE_ASSIGN_OR_RETURN(pipeline::SongPlan plan, pipeline::PlanSong(frames, model.config().pipeline, o.mode));
  const std::vector<float> music = pipeline::PlanMusic(plan, features.data(), dims);
  pipeline::GlobalStageOptions gopt;
  gopt.sampler = o.global_sampler;
  gopt.seed = o.seed;
  gopt.generator = o.generator;
  gopt.threads = o.threads;
  if (progress_ != nullptr) {
    gopt.observer = [progress = progress_](int, const diffusion::StepInfo&) {
      progress->global_steps.fetch_add(1, std::memory_order_relaxed);
      return true;
    };
  }
  LODGE_ASSIGN_OR_RETURN(pipeline::GlobalStageResult global, pipeline::RunGlobalStage(model, plan, music, gopt));
  LODGE_ASSIGN_OR_RETURN(std::vector<pipeline::SegmentJob> jobs,
                         pipeline::BuildSegmentJobs(model, plan, music, global, o, nullptr));
  PlannedJob planned;
  planned.plan = nlohmann::json({{"song_frames", frames}, {"mode", pipeline::CompatModeName(o.mode)}}).dump();
  planned.tasks.resize(jobs.size());
  for (size_t i = 0; i < jobs.size(); ++i) {
    transport::SegmentJobToProto(jobs[i], kMotionChannels, &planned.tasks[i]);
  }
  return planned;
}

StatusOr<std::vector<uint8_t>> PipelineBackend::Stitch(const std::string& plan_text,
                                                       const std::vector<v1::Tensor>& windows) const {
  auto j = nlohmann::json::parse(plan_text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.contains("song_frames") || !j.contains("mode") || !j["song_frames"].is_number_integer() ||
      !j["mode"].is_string()) {
    return DataLossError("stored plan is not {\"song_frames\", \"mode\"} JSON: " + plan_text.substr(0, 80));
  }
  LODGE_ASSIGN_OR_RETURN(pipeline::CompatMode mode, pipeline::ParseCompatMode(j["mode"].get<std::string>(), "plan mode"));
  LODGE_ASSIGN_OR_RETURN(pipeline::SongPlan plan,
                         pipeline::PlanSong(j["song_frames"].get<int64_t>(), model_->config().pipeline, mode));
  std::vector<pipeline::SegmentResult> results;
  results.reserve(windows.size());
  for (size_t i = 0; i < windows.size(); ++i) {
    LODGE_ASSIGN_OR_RETURN(pipeline::SegmentResult r,
                           transport::SegmentResultFromProto(windows[i], static_cast<int>(i),
                                                             plan.layout.local_window, kMotionChannels));
    results.push_back(std::move(r));
  }
  LODGE_ASSIGN_OR_RETURN(std::vector<float> motion, pipeline::Stitch(plan, results));
  return SerializeNpy(MakeNpyFloat32({plan.output_frames, kMotionChannels}, motion.data()));
}

Status PipelineBackend::WriteOutputs(const v1::JobSpec& spec, const std::string& dir, const std::string& stem,
                                     const std::vector<uint8_t>& motion_npy,
                                     const std::vector<std::string>& window_numerics) const {
  motion::JobOutputOptions out;
  out.basename = stem;
  for (const std::string& e : spec.exports()) {
    LODGE_ASSIGN_OR_RETURN(motion::ExportFormat f, motion::ParseExportFormat(e));
    out.formats.push_back(f);
  }
  out.video = spec.video();
  out.render.audio_path = spec.audio_path();
  nlohmann::json j;
  j["format"] = "lodge-motion";
  j["format_version"] = 1;
  j["motion_file"] = stem + ".npy";
  j["layout"] = "contact 4 | root x,y,z 3 | 22 joints x 6D 132 (official LODGE layout, unnormalized)";
  j["fps"] = model_->config().pipeline.fps;
  j["song"] = spec.song();
  j["model"] = {{"hash", model_->bundle().model_hash()}, {"untrained", model_->bundle().untrained()}};
  if (model_->bundle().untrained()) j["warning"] = "random, untrained bundle: the output is not a dance";
  j["seed"] = spec.seed();
  // Canonical numerics (common/pipeline/numerics.h; "" = a worker that reported none).
  j["numerics"] = {{"global", numerics_}, {"windows", window_numerics}};
  j["options"] = {{"compat", spec.compat().empty() ? "improved" : spec.compat()},
                  {"noise", v1::NoiseGenerator_Name(spec.noise())},
                  {"genre", spec.genre()},
                  {"global_steps", spec.global_steps()},
                  {"num_keyframes", spec.keyframes_size()},
                  {"exports", std::vector<std::string>(spec.exports().begin(), spec.exports().end())},
                  {"video", spec.video()}};
  out.sidecar_json = j.dump(2) + "\n";
  LODGE_ASSIGN_OR_RETURN(NpyArray a, ParseNpy(motion_npy.data(), motion_npy.size(), "stitched motion of " + stem));
  if (a.shape.size() != 2 || a.shape[1] != kMotionChannels) {
    return InternalError("stitched motion of " + stem + " is " + a.ShapeString());
  }
  motion::Motion m;
  m.frames = a.shape[0];
  m.data = a.ToFloat();
  motion::Skeleton skeleton = motion::DefaultSkeleton();
  const std::string rest(motion::kRestJointsTensor);
  if ((!out.formats.empty() || out.video) && model_->bundle().Has(rest)) {
    LODGE_ASSIGN_OR_RETURN(bundle::ConstTensor t, model_->bundle().Tensor(rest, {motion::kNumSmplxJoints, 3}));
    LODGE_ASSIGN_OR_RETURN(skeleton, motion::SkeletonFromRestJoints(t.data, t.shape, "model " + rest));
  }
  LODGE_ASSIGN_OR_RETURN(motion::JobOutputFiles files, motion::WriteJobOutputs(dir, m, skeleton, out));
  (void)files;
  return OkStatus();
}

}  // namespace lodge::coordinator
