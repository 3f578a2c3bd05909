// Benchmark (not a test): the resampy kaiser_best kernel, plain vs phase-locked lanes, on 60 s
// of noise-like stereo-mixed input, 44100 -> 15360 and 44100 -> 22050, one thread. Prints the
// thread CPU time (robust on a shared machine) and wall time of each, and the ratio.
// Usage: resample_bench [--seconds S]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <string>
#include <vector>

#include "common/audio/resample.h"

namespace {
double CpuNow() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}
}  // namespace

int main(int argc, char** argv) {
  double seconds = 60;
  if (argc == 3 && std::string(argv[1]) == "--seconds") seconds = std::atof(argv[2]);
  std::vector<float> x(static_cast<size_t>(seconds * 44100));
  uint32_t s = 1;
  for (float& v : x) {
    s = s * 1664525u + 1013904223u;
    v = static_cast<float>(static_cast<int32_t>(s)) * 2e-10f;
  }
  for (double target : {15360.0, 22050.0}) {
    double cpu[2], wall[2];
    for (int lanes = 0; lanes < 2; ++lanes) {
      lodge::audio::ResampleOptions o;
      o.phase_locked_lanes = lanes == 1;
      const double c0 = CpuNow();
      const auto w0 = std::chrono::steady_clock::now();
      auto y = lodge::audio::ResampyResample(x.data(), x.size(), 44100, target, o);
      cpu[lanes] = CpuNow() - c0;
      wall[lanes] = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
      if (!y.ok()) return 1;
    }
    std::printf(
        "44100 -> %.0f, %.0f s input: plain %.3f s CPU (%.3f wall), lanes %.3f s CPU (%.3f wall): "
        "%.2fx\n",
        target, seconds, cpu[0], wall[0], cpu[1], wall[1], cpu[0] / cpu[1]);
  }
  return 0;
}
