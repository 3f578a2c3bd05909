// cluster_overhead_bench: the coordinator's cost per segment (protobuf serialization of the
// task and result, scheduler bookkeeping, the SQLite result transaction with WAL +
// synchronous=FULL on disk) against the compute of that segment (pipeline::RunSegment), both
// measured here, side by side. Goal: overhead < 1 % of compute.
//
//   cluster_overhead_bench [--preset full|tiny] [--segments N] [--dir DIR]
//
// The model is a random bundle of the preset (same shapes as the real checkpoints; compute
// time does not depend on the weights' values); the segment is a real SegmentJob from the
// global stage (1 global step, to save time; the local sampler runs its default 50 DDIM steps).
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "common/base/file_util.h"
#include "common/base/npy.h"
#include "common/bundle/config.h"
#include "common/convert/random_bundle.h"
#include "common/pipeline/generate.h"
#include "common/pipeline_wire/segment_convert.h"
#include "common/transport/clock.h"
#include "coordinator/job_store.h"
#include "coordinator/pipeline_backend.h"
#include "coordinator/scheduler.h"
#include "coordinator/worker_registry.h"
#include "lodge/v1/worker.pb.h"

namespace {

using namespace lodge;
using SteadyClock = std::chrono::steady_clock;  // not lodge::Clock (using namespace lodge)

double Seconds(SteadyClock::time_point a, SteadyClock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// Hands out N copies of one real task; stitching is per job, not per segment, and skipped.
class RepeatBackend final : public coordinator::JobBackend {
 public:
  RepeatBackend(v1::SegmentTask task, int n, std::string hash)
      : task_(std::move(task)), n_(n), hash_(std::move(hash)) {}
  const std::string& model_hash() const override { return hash_; }
  StatusOr<coordinator::PlannedJob> Plan(const v1::JobSpec&) const override {
    coordinator::PlannedJob p;
    p.plan = "bench";
    p.tasks.assign(static_cast<size_t>(n_), task_);
    return p;
  }
  StatusOr<std::vector<uint8_t>> Stitch(const std::string&,
                                        const std::vector<v1::Tensor>&) const override {
    return std::vector<uint8_t>{0};
  }

 private:
  v1::SegmentTask task_;
  int n_;
  std::string hash_;
};

}  // namespace

int main(int argc, char** argv) {
  std::string preset = "full", dir = "/tmp/lodge-cluster-bench";
  int segments = 200;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--preset"))
      preset = argv[i + 1];
    else if (!std::strcmp(argv[i], "--segments"))
      segments = std::atoi(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--dir"))
      dir = argv[i + 1];
  }
  auto fail = [](const Status& st) {
    std::fprintf(stderr, "cluster_overhead_bench: %s\n", st.ToString().c_str());
    return 1;
  };
  if (Status st = MakeDirectories(dir); !st.ok()) return fail(st);
  auto p = bundle::ParsePreset(preset);
  if (!p.ok()) return fail(p.status());
  const std::string bundle_path = dir + "/random-" + preset + ".safetensors";
  if (Status st = bundle::WriteRandomBundle(bundle_path, bundle::PresetConfig(*p), 1); !st.ok())
    return fail(st);
  auto model = pipeline::LodgeModel::Load(bundle_path);
  if (!model.ok()) return fail(model.status());

  // One real segment task from the global stage.
  std::vector<float> f(1300 * 35);
  for (size_t i = 0; i < f.size(); ++i)
    f[i] = static_cast<float>(std::sin(0.01 * static_cast<double>(i)));
  const auto npy = SerializeNpy(MakeNpyFloat32({1300, 35}, f.data()));
  v1::JobSpec spec;
  spec.set_song("bench");
  spec.set_features_npy(std::string(npy.begin(), npy.end()));
  transport::SamplerOptionsToProto(pipeline::DefaultLocalSamplerOptions(), spec.mutable_sampler());
  spec.set_global_steps(1);
  coordinator::PipelineBackend backend(*model, 1);
  auto planned = backend.Plan(spec);
  if (!planned.ok()) return fail(planned.status());
  v1::SegmentTask task = planned->tasks[0];

  // Compute: RunSegment on one thread, as a worker's compute thread runs it.
  auto job = transport::SegmentJobFromProto(task);
  if (!job.ok()) return fail(job.status());
  auto ws = pipeline::MakeSegmentWorkspace(**model);
  const auto c0 = SteadyClock::now();
  auto result = pipeline::RunSegment(**model, *job, ws.get());
  const auto c1 = SteadyClock::now();
  if (!result.ok()) return fail(result.status());
  const double compute = Seconds(c0, c1);
  v1::SegmentResult proto_result;
  transport::SegmentResultToProto(*result, 139, proto_result.mutable_motion(), nullptr);

  // Coordinator bookkeeping per segment, with a real on-disk store.
  const std::string db = dir + "/bench.db";
  std::remove(db.c_str());
  std::remove((db + "-wal").c_str());
  auto store = coordinator::JobStore::Open(db);
  if (!store.ok()) return fail(store.status());
  transport::SystemClock clock;
  RepeatBackend repeat(task, segments, "bench-hash");
  coordinator::SchedulerOptions sopt;
  sopt.output_dir = dir + "/out";
  coordinator::Scheduler scheduler(store->get(), &repeat, &clock, sopt);
  coordinator::WorkerRegistry registry(&clock, std::chrono::milliseconds(1000), 3);
  coordinator::WorkerEntry w;
  w.identity = "w";
  w.model_hash = "bench-hash";
  w.capacity = 1;
  registry.Add(w);
  auto id = scheduler.Submit(spec);
  if (!id.ok()) return fail(id.status());
  scheduler.OnPlanned(*id, repeat.Plan(spec));
  double t_assign = 0, t_result = 0, t_worker_wire = 0;
  for (int i = 0; i < segments; ++i) {
    const auto a0 = SteadyClock::now();
    auto d = scheduler.AssignWork(registry);
    v1::CoordinatorToWorker out;
    *out.mutable_segment() = std::move(d.at(0).task);
    std::string wire = out.SerializeAsString();
    const auto a1 = SteadyClock::now();
    // Worker side of the wire (not coordinator time; reported separately).
    v1::CoordinatorToWorker in;
    in.ParseFromString(wire);
    auto wjob = transport::SegmentJobFromProto(in.segment());
    v1::WorkerToCoordinator reply;
    *reply.mutable_result() = proto_result;
    reply.mutable_result()->set_job_id(*id);
    reply.mutable_result()->set_window_index(in.segment().window_index());
    reply.mutable_result()->set_attempt(in.segment().attempt());
    std::string back = reply.SerializeAsString();
    const auto a2 = SteadyClock::now();
    v1::WorkerToCoordinator got;
    got.ParseFromString(back);
    const Status stored = scheduler.OnResult("w", registry, got.result());
    const auto a3 = SteadyClock::now();
    if (!stored.ok()) return fail(stored);
    if (!wjob.ok()) return fail(wjob.status());
    t_assign += Seconds(a0, a1);
    t_worker_wire += Seconds(a1, a2);
    t_result += Seconds(a2, a3);
  }
  const double per = (t_assign + t_result) / segments;
  std::printf("preset %s, one segment: %d frames, %d DDIM steps\n", preset.c_str(), job->frames,
              job->sampler.steps);
  std::printf("segment compute (RunSegment, 1 thread):        %10.3f ms\n", compute * 1e3);
  std::printf("coordinator per segment: dispatch (assign+ser) %10.3f ms\n",
              t_assign / segments * 1e3);
  std::printf("coordinator per segment: result (parse+store)  %10.3f ms\n",
              t_result / segments * 1e3);
  std::printf("coordinator per segment: total                 %10.3f ms = %.4f %% of compute\n",
              per * 1e3, 100.0 * per / compute);
  std::printf("worker wire per segment (parse task, ser result) %8.3f ms = %.4f %% of compute\n",
              t_worker_wire / segments * 1e3, 100.0 * t_worker_wire / segments / compute);
  std::printf("(%d segments through the scheduler and an on-disk SQLite store in %s)\n", segments,
              dir.c_str());
  return 0;
}
