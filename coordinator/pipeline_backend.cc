#include "coordinator/pipeline_backend.h"

#include <nlohmann/json.hpp>

#include "common/base/npy.h"
#include "common/motion_export/job_outputs.h"
#include "common/pipeline/global_stage.h"
#include "common/pipeline/job_record.h"
#include "common/pipeline/plan.h"
#include "common/pipeline_wire/global_convert.h"
#include "common/pipeline_wire/job_spec_check.h"
#include "common/pipeline_wire/job_spec_convert.h"
#include "common/pipeline_wire/keyframe_convert.h"
#include "common/pipeline_wire/segment_convert.h"
#include "common/transport/tensor_convert.h"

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
    return InvalidArgumentError("features of song " + spec.song() +
                                ": expected a (T, 35) float array, got " + a.ShapeString());
  }
  *frames = a.shape[0];
  *dims = static_cast<int>(a.shape[1]);
  return a.ToFloat();
}

// The persisted plan: PlanSong's inputs (song_frames, mode; Stitch plans again from them) and
// the sizes the job record shows, so the record needs no PlanSong.
std::string PlanJson(const pipeline::SongPlan& plan) {
  return nlohmann::json({{"song_frames", plan.song_frames},
                         {"mode", pipeline::CompatModeName(plan.mode)},
                         {"output_frames", plan.output_frames},
                         {"local_windows", plan.local_num},
                         {"global_windows", plan.global_num},
                         {"flag", plan.flag}})
      .dump();
}

// The sizes of a persisted plan (0 where a plan stored by an older version lacks them).
StatusOr<pipeline::JobRecordPlan> PlanSummaryOf(const std::string& text) {
  const auto j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) {
    return DataLossError("stored plan is not JSON: " + text.substr(0, 80));
  }
  auto integer = [&j](const char* key) -> int64_t {
    return j.contains(key) && j[key].is_number_integer() ? j[key].get<int64_t>() : 0;
  };
  pipeline::JobRecordPlan p;
  p.song_frames = integer("song_frames");
  p.output_frames = integer("output_frames");
  p.local_windows = static_cast<int>(integer("local_windows"));
  p.global_windows = static_cast<int>(integer("global_windows"));
  p.flag = static_cast<int>(integer("flag"));
  return p;
}

}  // namespace

StatusOr<pipeline::GenerateOptions> GenerateOptionsFromSpec(const v1::JobSpec& spec,
                                                            const pipeline::LodgeModel& model) {
  return transport::GenerateOptionsFromJobSpec(spec, model.config().local.num_genres);
}

StatusOr<std::unique_ptr<PipelineBackend>> PipelineBackend::Load(const std::string& bundle_path,
                                                                 int threads) {
  LODGE_ASSIGN_OR_RETURN(std::shared_ptr<const pipeline::LodgeModel> model,
                         pipeline::LodgeModel::Load(bundle_path));
  auto backend = std::make_unique<PipelineBackend>(std::move(model), threads);
  backend->model_path_ = bundle_path;
  return backend;
}

Status PipelineBackend::ValidateSpec(const v1::JobSpec& spec) const {
  LODGE_RETURN_IF_ERROR(GenerateOptionsFromSpec(spec, *model_).status());
  if (spec.features_npy().empty()) return OkStatus();  // a shared path: checked when planned
  return transport::CheckJobSpecFeatures(spec, spec.features_npy(), model_->config().pipeline,
                                         model_->config().global.cond_dim,
                                         "features of song " + spec.song());
}

StatusOr<PipelineBackend::PreparedSong> PipelineBackend::Prepare(const v1::JobSpec& spec) const {
  const pipeline::LodgeModel& model = *model_;
  PreparedSong song;
  LODGE_ASSIGN_OR_RETURN(song.options, GenerateOptionsFromSpec(spec, model));
  song.options.threads = threads_;
  int dims = 0;
  LODGE_ASSIGN_OR_RETURN(std::vector<float> features, LoadFeatures(spec, &song.frames, &dims));
  LODGE_RETURN_IF_ERROR(
      pipeline::ValidateFeatures(features.data(), song.frames, dims, model.config().global.cond_dim)
          .WithContext("song " + spec.song()));
  // The stages of pipeline::Generate up to the local stage, with the same options.
  if (planned_ && planned_->song_frames == song.frames && planned_->mode == song.options.mode) {
    song.plan = *planned_;  // PlanSong's result for these inputs, made by the caller
  } else {
    LODGE_ASSIGN_OR_RETURN(
        song.plan, pipeline::PlanSong(song.frames, model.config().pipeline, song.options.mode));
  }
  song.music = pipeline::PlanMusic(song.plan, features.data(), dims);
  song.global.sampler = song.options.global_sampler;
  song.global.seed = song.options.seed;
  song.global.generator = song.options.generator;
  song.global.threads = song.options.threads;
  return song;
}

StatusOr<PlannedJob> PipelineBackend::SegmentTasks(
    const PreparedSong& song, const pipeline::GlobalStageResult& global) const {
  LODGE_ASSIGN_OR_RETURN(
      std::vector<pipeline::SegmentJob> jobs,
      pipeline::BuildSegmentJobs(*model_, song.plan, song.music, global, song.options, nullptr));
  PlannedJob planned;
  planned.plan = PlanJson(song.plan);
  planned.tasks.resize(jobs.size());
  for (size_t i = 0; i < jobs.size(); ++i) {
    transport::SegmentJobToProto(jobs[i], kMotionChannels, &planned.tasks[i]);
  }
  return planned;
}

StatusOr<PlannedJob> PipelineBackend::Plan(const v1::JobSpec& spec) const {
  return PlanWithProgress(spec, nullptr);
}

StatusOr<PlannedJob> PipelineBackend::PlanWithProgress(const v1::JobSpec& spec,
                                                       PlanProgress* job_progress) const {
  LODGE_ASSIGN_OR_RETURN(PreparedSong song, Prepare(spec));
  if (job_progress != nullptr) {
    job_progress->steps_total =
        static_cast<int64_t>(song.plan.global_num) * song.global.sampler.steps;
  }
  if (progress_ != nullptr || job_progress != nullptr) {
    song.global.observer = [progress = progress_, job_progress](int, const diffusion::StepInfo&) {
      if (progress != nullptr) progress->global_steps.fetch_add(1, std::memory_order_relaxed);
      if (job_progress != nullptr) job_progress->steps_done.fetch_add(1, std::memory_order_relaxed);
      return true;
    };
  }
  LODGE_ASSIGN_OR_RETURN(pipeline::GlobalStageResult global,
                         pipeline::RunGlobalStage(*model_, song.plan, song.music, song.global));
  return SegmentTasks(song, global);
}

StatusOr<std::vector<v1::GlobalTask>> PipelineBackend::PlanGlobal(const v1::JobSpec& spec) const {
  LODGE_ASSIGN_OR_RETURN(PreparedSong song, Prepare(spec));
  LODGE_ASSIGN_OR_RETURN(
      std::vector<pipeline::GlobalWindowJob> jobs,
      pipeline::BuildGlobalWindowJobs(*model_, song.plan, song.music, song.global));
  std::vector<v1::GlobalTask> tasks(jobs.size());
  for (size_t g = 0; g < jobs.size(); ++g) {
    transport::GlobalWindowJobToProto(jobs[g], song.plan.layout.global_sample_len, kMotionChannels,
                                      &tasks[g]);
  }
  return tasks;
}

StatusOr<PlannedJob> PipelineBackend::PlanFromGlobal(
    const v1::JobSpec& spec, const std::vector<v1::Tensor>& global_motions) const {
  LODGE_ASSIGN_OR_RETURN(PreparedSong song, Prepare(spec));
  std::vector<std::vector<float>> motions;
  for (size_t g = 0; g < global_motions.size(); ++g) {
    LODGE_ASSIGN_OR_RETURN(
        motions.emplace_back(),
        transport::TensorFromProto(
            global_motions[g], {song.plan.layout.global_sample_len, kMotionChannels},
            "global window " + std::to_string(g) + " of song " + spec.song()));
  }
  LODGE_ASSIGN_OR_RETURN(pipeline::GlobalStageResult global,
                         pipeline::GlobalStageFromWindows(song.plan, std::move(motions)));
  return SegmentTasks(song, global);
}

StatusOr<pipeline::SongPlan> PipelineBackend::StitchPlanOf(const std::string& plan_text,
                                                           pipeline::CompatMode mode) const {
  LODGE_ASSIGN_OR_RETURN(const pipeline::JobRecordPlan sizes, PlanSummaryOf(plan_text));
  const bundle::PipelineConfig& layout = model_->config().pipeline;
  if (sizes.local_windows <= 0) {
    // A plan stored before the sizes were carried: plan again from song_frames and mode.
    return pipeline::PlanSong(sizes.song_frames, layout, mode);
  }
  if (sizes.output_frames <= 0 ||
      sizes.output_frames > static_cast<int64_t>(sizes.local_windows) * layout.local_window) {
    return DataLossError("stored plan has " + std::to_string(sizes.output_frames) +
                         " output frames for " + std::to_string(sizes.local_windows) +
                         " windows: " + plan_text.substr(0, 80));
  }
  pipeline::SongPlan plan;
  plan.mode = mode;
  plan.layout = layout;
  plan.song_frames = sizes.song_frames;
  plan.output_frames = sizes.output_frames;
  plan.local_num = sizes.local_windows;
  plan.global_num = sizes.global_windows;
  plan.flag = sizes.flag;
  return plan;
}

StatusOr<std::vector<uint8_t>> PipelineBackend::Stitch(
    const std::string& plan_text, const std::vector<v1::Tensor>& windows) const {
  auto j = nlohmann::json::parse(plan_text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.contains("song_frames") || !j.contains("mode") ||
      !j["song_frames"].is_number_integer() || !j["mode"].is_string()) {
    return DataLossError("stored plan is not {\"song_frames\", \"mode\"} JSON: " +
                         plan_text.substr(0, 80));
  }
  LODGE_ASSIGN_OR_RETURN(pipeline::CompatMode mode,
                         pipeline::ParseCompatMode(j["mode"].get<std::string>(), "plan mode"));
  LODGE_ASSIGN_OR_RETURN(pipeline::SongPlan plan, StitchPlanOf(plan_text, mode));
  std::vector<pipeline::SegmentResult> results;
  results.reserve(windows.size());
  for (size_t i = 0; i < windows.size(); ++i) {
    LODGE_ASSIGN_OR_RETURN(
        pipeline::SegmentResult r,
        transport::SegmentResultFromProto(windows[i], static_cast<int>(i), plan.layout.local_window,
                                          kMotionChannels));
    results.push_back(std::move(r));
  }
  LODGE_ASSIGN_OR_RETURN(std::vector<float> motion, pipeline::Stitch(plan, results));
  return SerializeNpy(MakeNpyFloat32({plan.output_frames, kMotionChannels}, motion.data()));
}

Status PipelineBackend::WriteOutputs(const FinishRequest& request,
                                     const std::vector<uint8_t>& motion_npy) const {
  const v1::JobSpec& spec = request.spec;
  motion::JobOutputOptions out;
  out.basename = request.stem;
  pipeline::JobRecordOutputs outputs;
  outputs.up = motion::UpAxisName(out.exports.up);
  for (const std::string& e : spec.exports()) {
    LODGE_ASSIGN_OR_RETURN(motion::ExportFormat f, motion::ParseExportFormat(e));
    out.formats.push_back(f);
    outputs.exports.push_back(e);
  }
  out.video = outputs.video = spec.video();
  out.render.audio_path = spec.audio_path();
  LODGE_ASSIGN_OR_RETURN(pipeline::JobRecord record, RecordOf(request));
  record.outputs = outputs;
  out.sidecar_json = pipeline::JobRecordJson(record);
  LODGE_ASSIGN_OR_RETURN(NpyArray a, ParseNpy(motion_npy.data(), motion_npy.size(),
                                              "stitched motion of " + request.stem));
  if (a.shape.size() != 2 || a.shape[1] != kMotionChannels) {
    return InternalError("stitched motion of " + request.stem + " is " + a.ShapeString());
  }
  motion::Motion m;
  m.frames = a.shape[0];
  m.data = a.ToFloat();
  motion::Skeleton skeleton = motion::DefaultSkeleton();
  const std::string rest(motion::kRestJointsTensor);
  if ((!out.formats.empty() || out.video) && model_->bundle().Has(rest)) {
    LODGE_ASSIGN_OR_RETURN(bundle::ConstTensor t,
                           model_->bundle().Tensor(rest, {motion::kNumSmplxJoints, 3}));
    LODGE_ASSIGN_OR_RETURN(skeleton,
                           motion::SkeletonFromRestJoints(t.data, t.shape, "model " + rest));
  }
  return motion::WriteJobOutputs(request.dir, m, skeleton, out).status();
}

StatusOr<pipeline::JobRecord> PipelineBackend::RecordOf(const FinishRequest& request) const {
  pipeline::JobRecord r;
  r.song = request.stem;
  r.fps = model_->config().pipeline.fps;
  r.model_hash = model_->bundle().model_hash();
  r.untrained = model_->bundle().untrained();
  r.precision = nn::ops::PrecisionName(model_->precision());
  LODGE_ASSIGN_OR_RETURN(r.options, GenerateOptionsFromSpec(request.spec, *model_));
  r.local_steps = r.options.local_sampler.kind == diffusion::SamplerKind::kDdim
                      ? r.options.local_sampler.steps
                      : model_->local_schedule().num_timesteps;
  LODGE_ASSIGN_OR_RETURN(r.plan, PlanSummaryOf(request.plan));
  r.numerics = numerics_;
  r.window_numerics = request.window_numerics;
  r.run.by = "lodge-coordinator";
  r.run.job_id = request.job_id;
  r.run.source = request.spec.features_path();
  r.run.model_path = model_path_;
  r.run.threads = threads_;
  return r;
}

}  // namespace lodge::coordinator
