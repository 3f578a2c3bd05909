// The cluster with the real pipeline (tiny golden networks, 2 DDIM steps per stage): the song
// through RunInProcess (coordinator + K workers, PipelineBackend + PipelineExecutor, the same
// code as lodge-coordinator/lodge-worker) gives byte-identical .npy bytes to pipeline::Generate
// (what `lodge generate` runs and writes) for K = 1, 2, 3 and both noise generators; and a
// SegmentJob survives the wire (SegmentJobToProto/FromProto) sampling to the same bytes.
#include <gtest/gtest.h>

#include <atomic>
#include <cstring>
#include <filesystem>

#include "common/base/file_util.h"
#include "common/base/npy.h"
#include "common/motion_export/export.h"
#include "common/pipeline/generate.h"
#include "common/pipeline/step_progress.h"
#include "common/pipeline_wire/global_convert.h"
#include "common/pipeline_wire/job_spec_convert.h"
#include "common/pipeline_wire/keyframe_convert.h"
#include "common/pipeline_wire/segment_convert.h"
#include "common/transport/tensor_convert.h"
#include "coordinator/pipeline_backend.h"
#include "local_cluster/local_cluster.h"
#include "tests/pipeline/tiny_model.h"
#include "tests/util/test_util.h"
#include "worker/pipeline_executor.h"

namespace lodge::testing {
namespace {

constexpr int64_t kFrames = 1300;  // improved mode: 6 local windows, 2 global windows

class ClusterPipelineTest : public ::testing::TestWithParam<std::tuple<int, v1::NoiseGenerator>> {
 protected:
  static void SetUpTestSuite() {
    auto m = pipeline_testing::TinyModel();
    ASSERT_TRUE(m.ok()) << m.status().ToString();
    model_ = new std::shared_ptr<const pipeline::LodgeModel>(*m);
  }
  static void TearDownTestSuite() { delete model_; }
  static std::shared_ptr<const pipeline::LodgeModel>* model_;

  v1::JobSpec Spec(v1::NoiseGenerator gen) {
    const std::vector<float> f = pipeline_testing::MusicRows(0, kFrames);
    const auto npy = SerializeNpy(MakeNpyFloat32({kFrames, 35}, f.data()));
    v1::JobSpec spec;
    spec.set_song("tiny_song");
    spec.set_features_npy(std::string(npy.begin(), npy.end()));
    spec.set_genre(3);
    spec.set_seed(1234);
    spec.set_noise(gen);
    spec.set_compat("improved");
    diffusion::SamplerOptions s = pipeline::DefaultLocalSamplerOptions();
    s.steps = 2;
    transport::SamplerOptionsToProto(s, spec.mutable_sampler());
    spec.set_global_steps(2);
    return spec;
  }
};
std::shared_ptr<const pipeline::LodgeModel>* ClusterPipelineTest::model_ = nullptr;

TEST_P(ClusterPipelineTest, InProcessClusterIsByteIdenticalToGenerate) {
  const auto [workers, gen] = GetParam();
  const v1::JobSpec spec = Spec(gen);
  // The single-process run, as `lodge generate` does it (and writes it: WriteNpy = SerializeNpy).
  auto options = coordinator::GenerateOptionsFromSpec(spec, **model_);
  ASSERT_TRUE(options.ok()) << options.status().ToString();
  const std::vector<float> f = pipeline_testing::MusicRows(0, kFrames);
  auto single = pipeline::Generate(**model_, f.data(), kFrames, 35, *options);
  ASSERT_TRUE(single.ok()) << single.status().ToString();
  const auto expected =
      SerializeNpy(MakeNpyFloat32({single->plan.output_frames, 139}, single->motion.data()));

  // With the progress counters and a live progress tick, as `lodge generate` runs it.
  pipeline::StepProgress steps;
  coordinator::PipelineBackend backend(*model_, /*threads=*/1, &steps);
  worker::PipelineExecutor executor(*model_, &steps);
  local_cluster::LocalClusterOptions lopt;
  lopt.workers = workers;
  lopt.capacity = 1;
  lopt.output_dir = ScratchDir();
  lopt.heartbeat_interval = std::chrono::milliseconds(250);  // robust on a loaded machine
  lopt.progress_interval = std::chrono::milliseconds(50);
  v1::JobState last = v1::JOB_STATE_UNSPECIFIED;
  int retries = 0;
  lopt.on_progress = [&](const v1::JobInfo& info) {
    last = info.state();
    retries = info.retries();
  };
  auto bytes = local_cluster::RunInProcess(backend, executor, spec, lopt);
  ASSERT_TRUE(bytes.ok()) << bytes.status().ToString();
  EXPECT_EQ(*bytes, expected) << workers << " worker(s)";
  EXPECT_EQ(last, v1::JOB_SUCCEEDED);
  EXPECT_EQ(steps.global_steps.load(), single->plan.global_num * 2);  // 2 DDIM steps per window
  // Exact unless a window ran again: on a loaded machine a worker may miss its 300 ms heartbeat
  // window and be evicted, and the repeated attempt (and the abandoned one, up to its cancel)
  // counts its steps too -- the flake "14 local steps instead of 12" of ClusterPipelineTest.(3,1).
  if (retries == 0) {
    EXPECT_EQ(steps.local_steps.load(), single->plan.local_num * 2);
  } else {
    EXPECT_GE(steps.local_steps.load(), single->plan.local_num * 2);
    EXPECT_LE(steps.local_steps.load(), (single->plan.local_num + retries) * 2);
  }
}

INSTANTIATE_TEST_SUITE_P(Workers, ClusterPipelineTest,
                         ::testing::Combine(::testing::Values(1, 2, 3),
                                            ::testing::Values(v1::NOISE_PHILOX,
                                                              v1::NOISE_CTRNORM1)));

// The global stage counts its steps into the job's PlanProgress (JobInfo.global_steps_*):
// every step of every global window, and the total known from the plan.
TEST_F(ClusterPipelineTest, PlanWithProgressCountsEveryGlobalStep) {
  const v1::JobSpec spec = Spec(v1::NOISE_PHILOX);
  coordinator::PipelineBackend backend(*model_, /*threads=*/1);
  coordinator::PlanProgress progress;
  auto planned = backend.PlanWithProgress(spec, &progress);
  ASSERT_TRUE(planned.ok()) << planned.status().ToString();
  EXPECT_EQ(progress.steps_total.load(), 2 * 2);  // 2 global windows x 2 DDIM steps (kFrames)
  EXPECT_EQ(progress.steps_done.load(), progress.steps_total.load());
  EXPECT_EQ(planned->tasks.size(), 6u);

  // The plan is carried: Stitch reads the persisted sizes (no PlanSong); a plan stored with only
  // {song_frames, mode} is planned again, to the same bytes; inconsistent sizes are DATA_LOSS.
  worker::PipelineExecutor executor(*model_);
  std::vector<v1::Tensor> windows;
  const std::atomic<bool> never{false};
  for (const v1::SegmentTask& t : planned->tasks) {
    auto w = executor.Run(t, 1, never);
    ASSERT_TRUE(w.ok()) << w.status().ToString();
    windows.push_back(*std::move(w));
  }
  auto carried = backend.Stitch(planned->plan, windows);
  ASSERT_TRUE(carried.ok()) << carried.status().ToString();
  auto replanned = backend.Stitch(R"({"song_frames": 1300, "mode": "improved"})", windows);
  ASSERT_TRUE(replanned.ok()) << replanned.status().ToString();
  EXPECT_EQ(*carried, *replanned);
  const std::string bad =
      R"({"song_frames": 1300, "mode": "improved", "output_frames": 9999, "local_windows": 6})";
  auto refused = backend.Stitch(bad, windows);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), StatusCode::kDataLoss);
  EXPECT_EQ(refused.status().message(),
            "stored plan has 9999 output frames for 6 windows: " + bad.substr(0, 80));
}

// One JobSpec <-> options mapping (job_spec_convert.h): options -> spec -> options is the
// identity on every mapped field, and the spec the CLI builds from options reads back as them.
TEST_F(ClusterPipelineTest, JobSpecAndOptionsMapBothWays) {
  pipeline::GenerateOptions o;
  o.mode = pipeline::CompatMode::kOfficial;
  o.generator = random::NoiseGenerator::kCtrNorm1;
  o.seed = 77;
  o.genre = 5;
  o.local_sampler.steps = 7;
  o.local_sampler.soft = 0.25f;
  o.global_sampler.steps = 9;
  pipeline::Keyframe k;
  k.frame = 12;
  k.pose.assign(139, 0.5f);
  k.source = "k.json keyframe #0";
  o.keyframes = {k};
  v1::JobSpec spec;
  transport::GenerateOptionsToJobSpec(o, &spec);
  EXPECT_EQ(spec.compat(), "official");
  EXPECT_EQ(spec.noise(), v1::NOISE_CTRNORM1);
  EXPECT_EQ(spec.global_steps(), 9);
  auto back = transport::GenerateOptionsFromJobSpec(spec, 16);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->mode, o.mode);
  EXPECT_EQ(back->generator, o.generator);
  EXPECT_EQ(back->seed, o.seed);
  EXPECT_EQ(back->genre, o.genre);
  EXPECT_EQ(back->local_sampler.steps, 7);
  EXPECT_EQ(back->local_sampler.soft, 0.25f);
  EXPECT_EQ(back->local_sampler.kind, o.local_sampler.kind);
  EXPECT_EQ(back->local_sampler.guidance_weight, o.local_sampler.guidance_weight);
  EXPECT_EQ(back->global_sampler.steps, 9);
  ASSERT_EQ(back->keyframes.size(), 1u);
  EXPECT_EQ(back->keyframes[0].frame, 12);
  EXPECT_EQ(back->keyframes[0].pose, k.pose);
  spec.set_genre(16);
  auto bad = transport::GenerateOptionsFromJobSpec(spec, 16);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().message(), "job genre 16 outside [0, 16)");
}

// `lodge submit --keyframes K.json` == `lodge generate --keyframes K.json`: the keyframes parsed
// from the JSON (as both CLIs do) go into the JobSpec; the cluster's output is byte-identical to
// Generate with the parsed keyframes, and differs from the unkeyframed output; the spec's exports
// and a sidecar land in the job's directory.
TEST_F(ClusterPipelineTest, KeyframedJobIsByteIdenticalToGenerate) {
  v1::JobSpec spec = Spec(v1::NOISE_PHILOX);
  auto base_options = coordinator::GenerateOptionsFromSpec(spec, **model_);
  ASSERT_TRUE(base_options.ok()) << base_options.status().ToString();
  auto keyframes = pipeline::ParseKeyframes(
      R"({"keyframes": [{"frame": 10, "pose": "rest"}, {"time": 25.0, "pose": "rest"}]})",
      ScratchDir(), "k.json", (*model_)->config().pipeline.fps);
  ASSERT_TRUE(keyframes.ok()) << keyframes.status().ToString();
  ASSERT_EQ(keyframes->size(), 2u);
  for (const auto& k : *keyframes) transport::KeyframeToProto(k, spec.add_keyframes());

  const std::vector<float> f = pipeline_testing::MusicRows(0, kFrames);
  pipeline::GenerateOptions with_keys = *base_options;
  with_keys.keyframes = *keyframes;
  auto single = pipeline::Generate(**model_, f.data(), kFrames, 35, with_keys);
  ASSERT_TRUE(single.ok()) << single.status().ToString();
  const auto expected =
      SerializeNpy(MakeNpyFloat32({single->plan.output_frames, 139}, single->motion.data()));
  auto plain = pipeline::Generate(**model_, f.data(), kFrames, 35, *base_options);
  ASSERT_TRUE(plain.ok()) << plain.status().ToString();
  ASSERT_NE(plain->motion, single->motion) << "the keyframes changed nothing";

  coordinator::PipelineBackend backend(*model_, /*threads=*/1);
  worker::PipelineExecutor executor(*model_);
  local_cluster::LocalClusterOptions lopt;
  lopt.workers = 2;
  lopt.output_dir = ScratchDir();
  lopt.heartbeat_interval = std::chrono::milliseconds(250);  // robust on a loaded machine
  // The job's directory also gets the spec's exports and a sidecar (issue #5 item 4).
  spec.add_exports("bvh");
  spec.add_exports("joints");
  auto bytes = local_cluster::RunInProcess(backend, executor, spec, lopt);
  ASSERT_TRUE(bytes.ok()) << bytes.status().ToString();
  EXPECT_EQ(*bytes, expected);
  std::vector<std::filesystem::path> job_dirs;
  for (const auto& e : std::filesystem::directory_iterator(lopt.output_dir))
    job_dirs.push_back(e.path());
  ASSERT_EQ(job_dirs.size(), 1u);
  const std::string job_dir = job_dirs[0].string();
  const std::string rest(motion::kRestJointsTensor);
  motion::Skeleton skeleton = motion::DefaultSkeleton();
  if ((*model_)->bundle().Has(rest)) {
    auto t = (*model_)->bundle().Tensor(rest, {motion::kNumSmplxJoints, 3});
    ASSERT_TRUE(t.ok());
    auto s = motion::SkeletonFromRestJoints(t->data, t->shape, rest);
    ASSERT_TRUE(s.ok());
    skeleton = *s;
  }
  motion::Motion m;
  m.frames = single->plan.output_frames;
  m.data = single->motion;
  const std::string ref_bvh = lopt.output_dir + "/ref.bvh";
  ASSERT_TRUE(motion::ExportMotion(motion::ExportFormat::kBvh, ref_bvh, skeleton, m).ok());
  auto got_bvh = ReadFileString(job_dir + "/tiny_song.bvh");
  ASSERT_TRUE(got_bvh.ok()) << got_bvh.status().ToString();
  EXPECT_EQ(*got_bvh, *ReadFileString(ref_bvh));
  EXPECT_TRUE(std::filesystem::exists(job_dir + "/tiny_song_joints.npy"));
  auto sidecar = ReadFileString(job_dir + "/tiny_song.json");
  ASSERT_TRUE(sidecar.ok()) << sidecar.status().ToString();
  EXPECT_NE(sidecar->find("\"num_keyframes\": 2"), std::string::npos) << *sidecar;
  EXPECT_EQ(*ReadFileString(job_dir + "/tiny_song.npy"),
            std::string(expected.begin(), expected.end()));
  // An unknown export is refused at submit.
  v1::JobSpec bad_export = spec;
  bad_export.add_exports("fbx");
  auto refused = local_cluster::RunInProcess(backend, executor, bad_export, lopt);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().code(), StatusCode::kInvalidArgument) << refused.status().ToString();
  EXPECT_NE(refused.status().message().find("fbx"), std::string::npos)
      << refused.status().ToString();

  // A keyframe outside the song fails the job with the keyframe named, as `lodge generate` does.
  v1::JobSpec outside = spec;
  outside.mutable_keyframes(1)->set_frame(5000);
  auto failed = local_cluster::RunInProcess(backend, executor, outside, lopt);
  ASSERT_FALSE(failed.ok());
  EXPECT_NE(failed.status().message().find("frame 5000 is outside the song"), std::string::npos)
      << failed.status().ToString();
  // A malformed keyframe is rejected with the keyframe and the field named.
  v1::JobSpec short_pose = spec;
  short_pose.mutable_keyframes(0)->mutable_pose()->RemoveLast();
  auto bad = coordinator::GenerateOptionsFromSpec(short_pose, **model_);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("keyframe #0"), std::string::npos)
      << bad.status().ToString();
  EXPECT_NE(bad.status().message().find("138 values"), std::string::npos)
      << bad.status().ToString();
}

// `--global-stage workers` (proto/README.md §5.7): each GlobalTask run by a worker's executor
// (any --threads) gives exactly its row of the coordinator's global stage, and PlanFromGlobal
// on those results gives Plan()'s segment tasks byte for byte; bad tasks are refused by size.
TEST_F(ClusterPipelineTest, GlobalTasksOnWorkersGiveTheCoordinatorsPlan) {
  for (v1::NoiseGenerator gen : {v1::NOISE_PHILOX, v1::NOISE_CTRNORM1}) {
    SCOPED_TRACE(v1::NoiseGenerator_Name(gen));
    const v1::JobSpec spec = Spec(gen);
    coordinator::PipelineBackend backend(*model_, 1);
    auto planned = backend.Plan(spec);
    ASSERT_TRUE(planned.ok()) << planned.status().ToString();
    auto globals = backend.PlanGlobal(spec);
    ASSERT_TRUE(globals.ok()) << globals.status().ToString();
    ASSERT_EQ(globals->size(), 2u);  // 1300 frames: 2 global windows
    auto options = coordinator::GenerateOptionsFromSpec(spec, **model_);
    const std::vector<float> f = pipeline_testing::MusicRows(0, kFrames);
    auto single = pipeline::Generate(**model_, f.data(), kFrames, 35, *options);
    ASSERT_TRUE(single.ok());
    worker::PipelineExecutor executor(*model_);
    std::atomic<bool> never{false};
    std::vector<v1::Tensor> motions;
    for (size_t g = 0; g < globals->size(); ++g) {
      v1::GlobalTask wire;
      ASSERT_TRUE(wire.ParseFromString((*globals)[g].SerializeAsString()));
      EXPECT_EQ(wire.noise().batch_index(), static_cast<int64_t>(g));
      EXPECT_EQ(wire.noise().invocation(), 0u);
      auto motion = executor.RunGlobal(wire, static_cast<int>(g) + 1, never);  // 1 and 2 threads
      ASSERT_TRUE(motion.ok()) << motion.status().ToString();
      auto values =
          transport::TensorFromProto(*motion, {single->global.rows, 139}, "global motion");
      ASSERT_TRUE(values.ok()) << values.status().ToString();
      EXPECT_EQ(0, std::memcmp(values->data(), single->global.motion.data() + g * values->size(),
                               values->size() * sizeof(float)))
          << "global window " << g;
      motions.push_back(*motion);
    }
    auto rebuilt = backend.PlanFromGlobal(spec, motions);
    ASSERT_TRUE(rebuilt.ok()) << rebuilt.status().ToString();
    EXPECT_EQ(rebuilt->plan, planned->plan);
    ASSERT_EQ(rebuilt->tasks.size(), planned->tasks.size());
    for (size_t i = 0; i < planned->tasks.size(); ++i) {
      EXPECT_EQ(rebuilt->tasks[i].SerializeAsString(), planned->tasks[i].SerializeAsString())
          << "window " << i;
    }
  }
  // Size-limited before anything is allocated: a task for another model, a lying tensor.
  coordinator::PipelineBackend backend(*model_, 1);
  auto globals = backend.PlanGlobal(Spec(v1::NOISE_PHILOX));
  ASSERT_TRUE(globals.ok());
  worker::PipelineExecutor executor(*model_);
  std::atomic<bool> never{false};
  v1::GlobalTask bad = (*globals)[0];
  bad.set_frames(1 << 30);
  auto r = executor.RunGlobal(bad, 1, never);
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("global task frames is 1073741824"), std::string::npos)
      << r.status().ToString();
  bad = (*globals)[0];
  bad.mutable_music()->mutable_data()->resize(100);
  r = executor.RunGlobal(bad, 1, never);
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("global task music"), std::string::npos)
      << r.status().ToString();
  bad = (*globals)[0];
  bad.set_rows(7);
  EXPECT_EQ(executor.RunGlobal(bad, 1, never).status().code(), StatusCode::kInvalidArgument);
}

TEST_F(ClusterPipelineTest, SegmentJobSurvivesTheWire) {
  const v1::JobSpec spec = Spec(v1::NOISE_PHILOX);
  coordinator::PipelineBackend backend(*model_, 1);
  auto planned = backend.Plan(spec);
  ASSERT_TRUE(planned.ok()) << planned.status().ToString();
  auto options = coordinator::GenerateOptionsFromSpec(spec, **model_);
  const std::vector<float> f = pipeline_testing::MusicRows(0, kFrames);
  auto single = pipeline::Generate(**model_, f.data(), kFrames, 35, *options);
  ASSERT_TRUE(single.ok());
  ASSERT_EQ(planned->tasks.size(), single->jobs.size());
  ASSERT_EQ(planned->tasks.size(), 6u);  // improved mode: 1300 frames padded to 6 windows
  for (size_t i = 0; i < planned->tasks.size(); ++i) {
    v1::SegmentTask wire;
    ASSERT_TRUE(wire.ParseFromString(planned->tasks[i].SerializeAsString()));
    auto job = transport::SegmentJobFromProto(wire);
    ASSERT_TRUE(job.ok()) << job.status().ToString();
    const pipeline::SegmentJob& orig = single->jobs[i];
    EXPECT_EQ(job->music, orig.music);
    EXPECT_EQ(job->constraint.mask.hard_rows, orig.constraint.mask.hard_rows);
    EXPECT_EQ(job->constraint.mask.soft_rows, orig.constraint.mask.soft_rows);
    EXPECT_EQ(job->constraint.mask.dims, orig.constraint.mask.dims);
    EXPECT_EQ(job->constraint.mask.pinned_rows, orig.constraint.mask.pinned_rows);
    EXPECT_EQ(job->noise.batch_index, orig.noise.batch_index);
    EXPECT_EQ(job->noise.batch_size, orig.noise.batch_size);
    EXPECT_EQ(job->genre, orig.genre);
    auto r = pipeline::RunSegment(**model_, *job);
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    EXPECT_EQ(
        0, std::memcmp(r->motion.data(), single->segments[i].motion.data(), r->motion.size() * 4))
        << "window " << i;
  }
  // Keyframe rows (pinned) survive too.
  pipeline::SegmentJob pinned = single->jobs[0];
  pinned.constraint.mask.pinned_rows = {0, 1};
  v1::SegmentTask pinned_task;
  transport::SegmentJobToProto(pinned, 139, &pinned_task);
  auto pinned_back = transport::SegmentJobFromProto(pinned_task);
  ASSERT_TRUE(pinned_back.ok()) << pinned_back.status().ToString();
  EXPECT_EQ(pinned_back->constraint.mask.pinned_rows, (std::vector<int32_t>{0, 1}));
  EXPECT_EQ(pinned_back->constraint.value.size(), pinned.constraint.value.size());
  // A corrupted task is rejected with the field named.
  v1::SegmentTask bad = planned->tasks[0];
  bad.mutable_constraint()->set_dims(0, 500);
  auto job = transport::SegmentJobFromProto(bad);
  EXPECT_EQ(job.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(job.status().message().find("dims"), std::string::npos);
  bad = planned->tasks[0];
  bad.mutable_noise()->set_batch_index(9);
  EXPECT_FALSE(transport::SegmentJobFromProto(bad).ok());
  // A small task whose constraint would expand to 16384 x 4096 floats (256 MiB) is refused
  // before anything is allocated for it.
  bad = planned->tasks[0];
  constexpr int kLongFrames = 16384;
  const std::vector<float> one_channel(kLongFrames, 0.0f);
  bad.set_frames(kLongFrames);
  bad.set_music_dims(1);
  transport::TensorToProto(one_channel.data(), {kLongFrames, 1}, bad.mutable_music());
  v1::Constraint* wide = bad.mutable_constraint();
  wide->set_frames(kLongFrames);
  wide->set_channels(4096);
  wide->clear_hard_rows();
  wide->clear_soft_rows();
  wide->clear_dims();
  wide->clear_pinned_rows();
  transport::TensorToProto(one_channel.data(), {0, 4096}, wide->mutable_values());
  job = transport::SegmentJobFromProto(bad);
  EXPECT_EQ(job.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(job.status().message().find("exceeds"), std::string::npos) << job.status().ToString();
}

}  // namespace
}  // namespace lodge::testing
