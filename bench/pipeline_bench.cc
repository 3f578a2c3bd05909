// Benchmark (not a test): the local stage of `lodge generate` (RunSegments over independent
// 256-frame windows) with 1 thread and with N threads, side by side, plus the global stage.
// Model: --model M.safetensors, or the golden tiny checkpoints converted to a temporary bundle.
//
// Usage: pipeline_bench [--model M] [--windows W] [--steps K] [--threads N] [--repeats R]
// Prints median wall seconds and process CPU seconds per configuration and the wall ratio.
// On a shared, oversubscribed machine wall ratios understate the parallel speedup; the CPU
// column shows the work is the same.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <string>
#include <vector>

#include "common/base/npy.h"
#include "common/convert/convert.h"
#include "common/pipeline/generate.h"
#include "common/pipeline/thread_pool.h"

namespace {

using Clock = std::chrono::steady_clock;
double ProcessCpu() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

struct Timing {
  double wall = 0, cpu = 0;
};

template <typename F>
Timing Median(int repeats, F&& f) {
  std::vector<Timing> t;
  for (int r = 0; r < repeats; ++r) {
    const auto w0 = Clock::now();
    const double c0 = ProcessCpu();
    f();
    t.push_back({std::chrono::duration<double>(Clock::now() - w0).count(), ProcessCpu() - c0});
  }
  std::sort(t.begin(), t.end(), [](const Timing& a, const Timing& b) { return a.wall < b.wall; });
  return t[t.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  std::string model_path;
  int windows = 8, steps = 10, threads = lodge::pipeline::ResolveThreads(0), repeats = 3;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--model")
      model_path = argv[i + 1];
    else if (a == "--windows")
      windows = std::atoi(argv[i + 1]);
    else if (a == "--steps")
      steps = std::atoi(argv[i + 1]);
    else if (a == "--threads")
      threads = std::atoi(argv[i + 1]);
    else if (a == "--repeats")
      repeats = std::atoi(argv[i + 1]);
  }
  if (model_path.empty()) {
    const std::string data = LODGE_TEST_DATA_DIR;
    model_path =
        (std::filesystem::temp_directory_path() / "lodge_pipeline_bench_tiny.safetensors").string();
    lodge::bundle::ConvertOptions o;
    o.global_checkpoint = data + "/golden/tiny_global/epoch=2999.ckpt";
    o.local_checkpoint = data + "/golden/tiny_local/epoch=299.ckpt";
    o.normalizer = data + "/golden/normalizer/Normalizer.pth";
    auto r = lodge::bundle::ConvertCheckpoints(o, model_path);
    if (!r.ok()) {
      std::fprintf(stderr, "%s\n", r.status().ToString().c_str());
      return 1;
    }
  }
  auto model = lodge::pipeline::LodgeModel::Load(model_path);
  if (!model.ok()) {
    std::fprintf(stderr, "%s\n", model.status().ToString().c_str());
    return 1;
  }
  const auto& cfg = (*model)->config();
  const int n = cfg.pipeline.local_window;
  const int64_t T = int64_t{windows} * n;
  // Synthetic, deterministic music features.
  std::vector<float> F(static_cast<size_t>(T) * cfg.global.cond_dim);
  for (size_t i = 0; i < F.size(); ++i)
    F[i] = static_cast<float>((i * 2654435761u) % 1000) / 1000.0f;
  lodge::pipeline::GenerateOptions o;
  o.local_sampler.steps = steps;
  o.global_sampler.steps = steps;
  o.threads = 1;
  auto base = lodge::pipeline::Generate(**model, F.data(), T, cfg.global.cond_dim, o);
  if (!base.ok()) {
    std::fprintf(stderr, "%s\n", base.status().ToString().c_str());
    return 1;
  }
  std::printf("model %s, %d local windows, %d DDIM steps, %d repeats\n", model_path.c_str(),
              windows, steps, repeats);
  Timing t1, tn;
  for (int th : {1, threads}) {
    const Timing t = Median(repeats, [&] {
      auto r = lodge::pipeline::RunSegments(**model, base->jobs, th, nullptr);
      if (!r.ok()) std::abort();
    });
    std::printf("local stage, %d thread(s): wall %.3f s, process CPU %.3f s\n", th, t.wall, t.cpu);
    (th == 1 ? t1 : tn) = t;
  }
  std::printf("local stage wall ratio 1 thread / %d threads: %.2f\n", threads, t1.wall / tn.wall);
  const auto music = lodge::pipeline::PlanMusic(base->plan, F.data(), cfg.global.cond_dim);
  lodge::pipeline::GlobalStageOptions g;
  g.sampler.steps = steps;
  g.threads = 1;
  const Timing tg = Median(repeats, [&] {
    auto r = lodge::pipeline::RunGlobalStage(**model, base->plan, music, g);
    if (!r.ok()) std::abort();
  });
  std::printf("global stage (%d windows), 1 thread: wall %.3f s, process CPU %.3f s\n",
              base->plan.global_num, tg.wall, tg.cpu);
  return 0;
}
