#include "tests/cluster/fake_pipeline.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "common/base/file_util.h"
#include "common/base/npy.h"
#include "common/transport/tensor_convert.h"

namespace lodge::testing {

std::vector<uint8_t> FakeFeaturesNpy(int frames, uint32_t seed) {
  std::vector<float> f(static_cast<size_t>(frames) * kFakeMusicDims);
  for (size_t i = 0; i < f.size(); ++i) {
    f[i] = static_cast<float>(std::sin(0.1 * static_cast<double>(i) + seed));
  }
  return SerializeNpy(MakeNpyFloat32({frames, kFakeMusicDims}, f.data()));
}

v1::JobSpec FakeSpec(const std::string& song, int frames, uint64_t seed) {
  v1::JobSpec spec;
  spec.set_song(song);
  const auto npy = FakeFeaturesNpy(frames, static_cast<uint32_t>(seed));
  spec.set_features_npy(std::string(npy.begin(), npy.end()));
  spec.set_genre(3);
  spec.set_seed(seed);
  spec.mutable_sampler()->set_soft(1.0f);
  spec.mutable_sampler()->set_steps(50);
  return spec;
}

namespace {

StatusOr<NpyArray> FakeFeatures(const v1::JobSpec& spec) {
  NpyArray features;
  if (!spec.features_path().empty()) {
    LODGE_ASSIGN_OR_RETURN(features, ReadNpy(spec.features_path()));
  } else {
    const std::string& b = spec.features_npy();
    LODGE_ASSIGN_OR_RETURN(features, ParseNpy(reinterpret_cast<const uint8_t*>(b.data()), b.size(),
                                              "features of " + spec.song()));
  }
  if (features.shape.size() != 2 || features.shape[1] != kFakeMusicDims) {
    return InvalidArgumentError("features of " + spec.song() + " have shape " +
                                features.ShapeString() + ", expected (T, 35)");
  }
  return features;
}

}  // namespace

StatusOr<coordinator::PlannedJob> FakeBackend::Plan(const v1::JobSpec& spec) const {
  if (on_plan) on_plan(spec);
  return PlanSegments(spec, nullptr);
}

StatusOr<std::vector<v1::GlobalTask>> FakeBackend::PlanGlobal(const v1::JobSpec& spec) const {
  if (on_plan) on_plan(spec);
  LODGE_ASSIGN_OR_RETURN(NpyArray features, FakeFeatures(spec));
  const std::vector<float> music = features.ToFloat();
  const int64_t frames = features.shape[0];
  const int windows = static_cast<int>((frames + kFakeGlobalFrames - 1) / kFakeGlobalFrames);
  std::vector<v1::GlobalTask> tasks(static_cast<size_t>(windows));
  for (int g = 0; g < windows; ++g) {
    std::vector<float> m(static_cast<size_t>(kFakeGlobalFrames) * kFakeMusicDims);
    for (size_t k = 0; k < m.size(); ++k) {
      m[k] =
          music[(static_cast<size_t>(g) * kFakeGlobalFrames * kFakeMusicDims + k) % music.size()];
    }
    v1::GlobalTask& t = tasks[static_cast<size_t>(g)];
    t.set_frames(kFakeGlobalFrames);
    t.set_music_dims(kFakeMusicDims);
    transport::TensorToProto(m.data(), {kFakeGlobalFrames, kFakeMusicDims}, t.mutable_music());
    t.set_rows(kFakeGlobalRows);
    t.set_nfeats(kFakeNfeats);
    t.mutable_sampler()->set_steps(spec.global_steps());
    t.mutable_noise()->set_generator(spec.noise());
    t.mutable_noise()->set_seed(spec.seed());
    t.mutable_noise()->set_batch_index(g);
    t.mutable_noise()->set_batch_size(windows);
  }
  return tasks;
}

StatusOr<coordinator::PlannedJob> FakeBackend::PlanFromGlobal(
    const v1::JobSpec& spec, const std::vector<v1::Tensor>& global_motions) const {
  if (global_motions.empty()) return InvalidArgumentError("no global window results");
  std::vector<std::vector<float>> global;
  for (size_t g = 0; g < global_motions.size(); ++g) {
    LODGE_ASSIGN_OR_RETURN(
        global.emplace_back(),
        transport::TensorFromProto(global_motions[g], {kFakeGlobalRows, kFakeNfeats},
                                   "global window " + std::to_string(g)));
  }
  return PlanSegments(spec, &global);
}

StatusOr<coordinator::PlannedJob> FakeBackend::PlanSegments(
    const v1::JobSpec& spec, const std::vector<std::vector<float>>* global) const {
  LODGE_ASSIGN_OR_RETURN(NpyArray features, FakeFeatures(spec));
  const std::vector<float> music = features.ToFloat();
  const int n = static_cast<int>(features.shape[0] / kFakeFrames);
  if (n == 0) return FailedPreconditionError("song " + spec.song() + " is shorter than 256 frames");
  coordinator::PlannedJob planned;
  planned.plan = std::to_string(n);
  for (int i = 0; i < n; ++i) {
    v1::SegmentTask t;
    t.set_frames(kFakeFrames);
    t.set_music_dims(kFakeMusicDims);
    t.set_nfeats(kFakeNfeats);
    transport::TensorToProto(music.data() + static_cast<size_t>(i) * kFakeFrames * kFakeMusicDims,
                             {kFakeFrames, kFakeMusicDims}, t.mutable_music());
    auto* c = t.mutable_constraint();
    c->set_frames(kFakeFrames);
    c->set_channels(kFakeNfeats);
    std::vector<int> rows;
    for (int r : {0, 1, 2, 3, 252, 253, 254, 255}) c->add_hard_rows(r);
    for (int r = 28; r < 36; ++r) c->add_soft_rows(r);
    for (int d = 0; d < kFakeNfeats; ++d) {
      if (d < 4 || d >= 7) c->add_dims(d);
    }
    std::vector<float> values(16 * kFakeNfeats);
    for (size_t k = 0; k < values.size(); ++k)
      values[k] = 0.001f * static_cast<float>(k % 97) + 0.1f * i;
    if (global != nullptr) {
      const size_t g =
          std::min(static_cast<size_t>(i) * kFakeFrames / kFakeGlobalFrames, global->size() - 1);
      const std::vector<float>& gm = (*global)[g];
      for (size_t k = 0; k < values.size(); ++k) values[k] += 0.01f * gm[k % gm.size()];
    }
    transport::TensorToProto(values.data(), {16, kFakeNfeats}, c->mutable_values());
    t.set_genre(spec.genre());
    *t.mutable_sampler() = spec.sampler();
    t.mutable_noise()->set_generator(spec.noise());
    t.mutable_noise()->set_seed(spec.seed());
    t.mutable_noise()->set_invocation(1);
    t.mutable_noise()->set_batch_index(i);
    t.mutable_noise()->set_batch_size(n);
    planned.tasks.push_back(std::move(t));
  }
  return planned;
}

StatusOr<coordinator::PlannedJob> FakeBackend::PlanWithProgress(
    const v1::JobSpec& spec, coordinator::PlanProgress* progress) const {
  if (progress != nullptr) {
    progress->steps_total = kFakePlanSteps;
    progress->steps_done = kFakePlanSteps / 2;
  }
  auto planned = Plan(spec);
  if (progress != nullptr) progress->steps_done = kFakePlanSteps;
  return planned;
}

Status FakeBackend::WriteOutputs(const coordinator::FinishRequest& request,
                                 const std::vector<uint8_t>& motion_npy) const {
  (void)motion_npy;
  if (on_write_outputs) on_write_outputs();
  if (fail_write_outputs.fetch_sub(1) > 0) {
    return ResourceExhaustedError("cannot write " + request.dir + "/" + request.stem +
                                  ".bvh: No space left on device");
  }
  fail_write_outputs = 0;
  return OkStatus();
}

StatusOr<std::vector<uint8_t>> FakeBackend::Stitch(const std::string& plan,
                                                   const std::vector<v1::Tensor>& windows) const {
  const int n = std::stoi(plan);
  if (static_cast<int>(windows.size()) != n) return InternalError("wrong window count");
  std::vector<float> all;
  for (size_t i = 0; i < windows.size(); ++i) {
    LODGE_ASSIGN_OR_RETURN(std::vector<float> w,
                           transport::TensorFromProto(windows[i], {kFakeFrames, kFakeNfeats},
                                                      "window " + std::to_string(i)));
    all.insert(all.end(), w.begin(), w.end());
  }
  return SerializeNpy(
      MakeNpyFloat32({static_cast<int64_t>(n) * kFakeFrames, kFakeNfeats}, all.data()));
}

StatusOr<v1::Tensor> FakeExecutor::Run(const v1::SegmentTask& task, int /*threads*/,
                                       const std::atomic<bool>& cancelled) const {
  if (on_start) on_start(task);
  if (task.window_index() == block_window && (!block_first_attempt_only || task.attempt() == 1)) {
    cancelled.wait(false);  // until the worker cancels (hand-back) or the process dies
    if (on_cancelled) on_cancelled(task);
    return CancelledError("segment cancelled");
  }
  if (task.window_index() == fail_window) {
    return UnavailableError("fake failure of window " + std::to_string(task.window_index()));
  }
  LODGE_ASSIGN_OR_RETURN(
      std::vector<float> music,
      transport::TensorFromProto(task.music(), {kFakeFrames, kFakeMusicDims}, "music"));
  const auto& c = task.constraint();
  LODGE_ASSIGN_OR_RETURN(
      std::vector<float> values,
      transport::TensorFromProto(c.values(), {c.hard_rows_size() + c.soft_rows_size(), kFakeNfeats},
                                 "constraint values"));
  std::vector<float> out(static_cast<size_t>(kFakeFrames) * kFakeNfeats);
  const double seed = static_cast<double>(task.noise().seed());
  for (int r = 0; r < kFakeFrames; ++r) {
    for (int d = 0; d < kFakeNfeats; ++d) {
      out[static_cast<size_t>(r) * kFakeNfeats + d] = static_cast<float>(
          0.5 * std::sin(0.001 * seed + 0.37 * task.noise().batch_index() + 0.013 * r + 0.029 * d) +
          0.25 * music[static_cast<size_t>(r) * kFakeMusicDims + d % kFakeMusicDims] +
          0.01 * task.genre() + 0.001 * task.sampler().soft());
    }
  }
  // Paste the constraint (rows in hard ∪ soft order as sent, masked dims).
  std::vector<int> rows(c.hard_rows().begin(), c.hard_rows().end());
  rows.insert(rows.end(), c.soft_rows().begin(), c.soft_rows().end());
  for (size_t k = 0; k < rows.size(); ++k) {
    for (int d : c.dims()) {
      out[static_cast<size_t>(rows[k]) * kFakeNfeats + d] = values[k * kFakeNfeats + d];
    }
  }
  v1::Tensor t;
  transport::TensorToProto(out.data(), {kFakeFrames, kFakeNfeats}, &t);
  return t;
}

StatusOr<v1::Tensor> FakeExecutor::RunGlobal(const v1::GlobalTask& task, int /*threads*/,
                                             const std::atomic<bool>& cancelled) const {
  if (on_global_start) on_global_start(task);
  if (task.window_index() == block_global_window &&
      (!block_first_attempt_only || task.attempt() == 1)) {
    cancelled.wait(false);  // until the worker cancels (hand-back) or the process dies
    return CancelledError("global task cancelled");
  }
  LODGE_ASSIGN_OR_RETURN(
      std::vector<float> music,
      transport::TensorFromProto(task.music(), {kFakeGlobalFrames, kFakeMusicDims}, "music"));
  std::vector<float> out(static_cast<size_t>(kFakeGlobalRows) * kFakeNfeats);
  for (size_t k = 0; k < out.size(); ++k) {
    out[k] = static_cast<float>(std::cos(0.01 * static_cast<double>(task.noise().seed()) +
                                         0.7 * task.noise().batch_index() +
                                         0.003 * static_cast<double>(k)) +
                                music[(k * 131) % music.size()]);
  }
  v1::Tensor t;
  transport::TensorToProto(out.data(), {kFakeGlobalRows, kFakeNfeats}, &t);
  return t;
}

StatusOr<std::vector<uint8_t>> FakeGlobalReference(const v1::JobSpec& spec,
                                                   const std::string& hash) {
  FakeBackend backend(hash);
  FakeExecutor executor(hash);
  std::atomic<bool> never{false};
  LODGE_ASSIGN_OR_RETURN(std::vector<v1::GlobalTask> globals, backend.PlanGlobal(spec));
  std::vector<v1::Tensor> motions;
  for (const auto& t : globals) {
    LODGE_ASSIGN_OR_RETURN(motions.emplace_back(), executor.RunGlobal(t, 1, never));
  }
  LODGE_ASSIGN_OR_RETURN(coordinator::PlannedJob planned, backend.PlanFromGlobal(spec, motions));
  std::vector<v1::Tensor> windows;
  for (const auto& t : planned.tasks) {
    LODGE_ASSIGN_OR_RETURN(v1::Tensor w, executor.Run(t, 1, never));
    windows.push_back(std::move(w));
  }
  return backend.Stitch(planned.plan, windows);
}

StatusOr<std::vector<uint8_t>> FakeReference(const v1::JobSpec& spec, const std::string& hash) {
  FakeBackend backend(hash);
  FakeExecutor executor(hash);
  LODGE_ASSIGN_OR_RETURN(coordinator::PlannedJob planned, backend.Plan(spec));
  std::vector<v1::Tensor> windows;
  std::atomic<bool> never{false};
  for (const auto& t : planned.tasks) {
    LODGE_ASSIGN_OR_RETURN(v1::Tensor w, executor.Run(t, 1, never));
    windows.push_back(std::move(w));
  }
  return backend.Stitch(planned.plan, windows);
}

v1::SegmentResult ComputeResult(const FakeExecutor& executor, const v1::SegmentTask& task) {
  std::atomic<bool> no{false};
  auto motion = executor.Run(task, 1, no);
  EXPECT_TRUE(motion.ok()) << motion.status().ToString();
  v1::SegmentResult r;
  r.set_job_id(task.job_id());
  r.set_window_index(task.window_index());
  r.set_attempt(task.attempt());
  if (motion.ok()) *r.mutable_motion() = *motion;
  return r;
}

}  // namespace lodge::testing
