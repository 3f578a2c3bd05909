// Bundle benchmarks: unpickling a checkpoint's data.pkl, converting the golden tiny
// checkpoints, opening a bundle, hashing it. Run: build/bench/bundle_bench
#include <benchmark/benchmark.h>

#include <filesystem>
#include <string>

#include "common/base/file_util.h"
#include "common/bundle/bundle.h"
#include "common/convert/convert.h"
#include "common/convert/pickle.h"
#include "common/convert/torch_file.h"

namespace {

std::string Golden(const std::string& rel) {
  return std::string(LODGE_TEST_DATA_DIR) + "/golden/" + rel;
}

lodge::bundle::ConvertOptions GoldenOptions() {
  return {Golden("tiny_global/epoch=2999.ckpt"), Golden("tiny_local/epoch=299.ckpt"),
          Golden("normalizer/Normalizer.pth"), ""};
}

std::string TempBundle() {
  return (std::filesystem::temp_directory_path() / "lodge_bundle_bench.safetensors").string();
}

void BM_OpenTorchCheckpoint(benchmark::State& state) {  // zip + unpickle data.pkl (local, 300 KB)
  for (auto _ : state) {
    auto f = lodge::bundle::TorchFile::Open(Golden("tiny_local/epoch=299.ckpt"));
    if (!f.ok()) state.SkipWithError(f.status().ToString().c_str());
    benchmark::DoNotOptimize(f);
  }
}
BENCHMARK(BM_OpenTorchCheckpoint)->Unit(benchmark::kMillisecond);

void BM_ConvertTiny(benchmark::State& state) {
  for (auto _ : state) {
    auto r = lodge::bundle::ConvertCheckpoints(GoldenOptions(), TempBundle());
    if (!r.ok()) state.SkipWithError(r.status().ToString().c_str());
  }
}
BENCHMARK(BM_ConvertTiny)->Unit(benchmark::kMillisecond);

void BM_OpenTinyBundle(benchmark::State& state) {
  if (!lodge::bundle::ConvertCheckpoints(GoldenOptions(), TempBundle()).ok()) {
    state.SkipWithError("convert failed");
    return;
  }
  for (auto _ : state) {
    auto b = lodge::bundle::Bundle::Open(TempBundle());
    if (!b.ok()) state.SkipWithError(b.status().ToString().c_str());
    benchmark::DoNotOptimize(b);
  }
}
BENCHMARK(BM_OpenTinyBundle)->Unit(benchmark::kMillisecond);

void BM_ModelHashTinyBundle(benchmark::State& state) {  // SHA-256 of the 7.6 MB file
  if (!lodge::bundle::ConvertCheckpoints(GoldenOptions(), TempBundle()).ok()) {
    state.SkipWithError("convert failed");
    return;
  }
  for (auto _ : state) {
    auto b = lodge::bundle::Bundle::Open(TempBundle());
    if (!b.ok()) state.SkipWithError(b.status().ToString().c_str());
    benchmark::DoNotOptimize((*b)->model_hash());
  }
}
BENCHMARK(BM_ModelHashTinyBundle)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
