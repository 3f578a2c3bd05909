// Benchmark: the chroma_cens and beat parts of the 35-dim features for a 3-minute song.
// Input: the golden full song's 15360 Hz signal (tests/data/golden/features/fullsong/revelation/
// y_15360.npy, 77.7 s) tiled to 180 s, and its onset envelopes tiled likewise. Prints the median
// of [reps] runs (default 5) of each stage: thread CPU time in milliseconds.
// Usage: chroma_beat_bench [reps]
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <functional>
#include <string>
#include <vector>

#include "common/audio/resample.h"
#include "common/audio/stft.h"
#include "common/base/npy.h"
#include "common/beat/beat_track.h"
#include "common/beat/tempo.h"
#include "common/chroma/chroma_cens.h"
#include "common/chroma/cqt.h"
#include "common/chroma/tuning.h"

namespace {

std::vector<float> LoadTiled(const std::string& rel, size_t n) {
  auto a = lodge::ReadNpy(std::string(LODGE_TEST_DATA_DIR) + "/" + rel);
  if (!a.ok()) {
    std::fprintf(stderr, "%s\n", a.status().ToString().c_str());
    std::exit(1);
  }
  const std::vector<float> v = a->ToFloat();
  std::vector<float> out(n);
  for (size_t i = 0; i < n; ++i) out[i] = v[i % v.size()];
  return out;
}

double ThreadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

// Median over reps of the calling thread's CPU time (everything here is single-threaded), which
// a shared machine inflates less than wall time.
double MedianMs(int reps, const std::function<void()>& fn) {
  std::vector<double> t;
  for (int r = 0; r < reps; ++r) {
    const double t0 = ThreadCpuMs();
    fn();
    t.push_back(ThreadCpuMs() - t0);
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

template <typename T>
void Check(const lodge::StatusOr<T>& s) {
  if (!s.ok()) {
    std::fprintf(stderr, "%s\n", s.status().ToString().c_str());
    std::exit(1);
  }
}

}  // namespace

int main(int argc, char** argv) {
  const int reps = argc > 1 ? std::atoi(argv[1]) : 5;
  constexpr double kSeconds = 180;
  const std::vector<float> y =
      LoadTiled("golden/features/fullsong/revelation/y_15360.npy", kSeconds * 15360);
  const std::vector<float> env =
      LoadTiled("golden/features/fullsong/revelation/onset_env.npy", 1 + y.size() / 512);
  const std::vector<float> env22 = LoadTiled(
      "golden/features/fullsong/revelation/onset_env_22050.npy", 1 + kSeconds * 22050 / 512);
  std::printf(
      "3-minute signal: %zu samples at 15360 Hz, %zu frames; %d reps, median thread CPU ms\n",
      y.size(), env.size(), reps);

  const double t_tuning = MedianMs(reps, [&] { Check(lodge::chroma::EstimateTuning(y, 15360)); });
  auto mag = lodge::audio::PowerSpectrogram(y.data(), static_cast<int64_t>(y.size()), {}, 1);
  Check(mag);
  const double t_pip = MedianMs(reps, [&] {
    volatile double tuning = lodge::chroma::EstimateTuningFromMagnitude(*mag, 15360, 2048, 12);
    (void)tuning;
  });
  const double t_cens_shared =
      MedianMs(reps, [&] { Check(lodge::chroma::ChromaCens(y, 15360, 512, &*mag)); });
  auto fb = lodge::chroma::CqtFilterbank::Create(15360, 512, lodge::chroma::kC1Hz, 84, 12);
  Check(fb);
  const double t_filterbank = MedianMs(reps, [&] {
    Check(lodge::chroma::CqtFilterbank::Create(15360, 512, lodge::chroma::kC1Hz, 84, 12));
  });
  const double t_decimate_general = MedianMs(reps, [&] {
    std::vector<float> cur = y;
    lodge::audio::ResampleOptions o;
    o.filter = lodge::audio::ResampleFilter::kKaiserFast;
    for (int i = 1; i < 7; ++i) {
      auto next = lodge::audio::LibrosaResample(cur.data(), static_cast<int64_t>(cur.size()), 2.0,
                                                1.0, true, o);
      Check(next);
      cur = std::move(*next);
    }
  });
  const double t_decimate = MedianMs(reps, [&] {
    std::vector<float> cur = y;
    auto dec = lodge::chroma::KaiserFastOctaveDecimator();
    for (int i = 1; i < 7; ++i) {
      auto next = dec(cur);
      Check(next);
      cur = std::move(*next);
    }
  });
  const double t_cqt = MedianMs(reps, [&] { Check(lodge::chroma::CqtMagnitude(**fb, y)); });
  // The CQT with the halvings precomputed: the octave STFTs and sparse products alone.
  std::vector<std::vector<float>> octaves{y};
  {
    auto dec = lodge::chroma::KaiserFastOctaveDecimator();
    for (int i = 1; i < 7; ++i) {
      auto next = dec(octaves.back());
      Check(next);
      octaves.push_back(std::move(*next));
    }
  }
  const lodge::chroma::OctaveDecimator cached =
      [&](std::span<const float> x) -> lodge::StatusOr<std::vector<float>> {
    for (size_t i = 0; i + 1 < octaves.size(); ++i) {
      if (octaves[i].size() == x.size()) return octaves[i + 1];
    }
    return lodge::InternalError("no cached octave");
  };
  const double t_resp =
      MedianMs(reps, [&] { Check(lodge::chroma::CqtMagnitude(**fb, y, cached)); });
  const double t_cens = MedianMs(reps, [&] { Check(lodge::chroma::ChromaCens(y, 15360, 512)); });
  const double t_tempo22 =
      MedianMs(reps, [&] { Check(lodge::beat::EstimateTempo(env22, 22050, 512, 120)); });
  const double t_beat =
      MedianMs(reps, [&] { Check(lodge::beat::BeatTrack(env, 15360, 512, 129.2, 100)); });
  std::printf("tuning estimate (STFT 2048 + piptrack)  %8.1f\n", t_tuning);
  std::printf("  piptrack + histogram (|STFT| given)   %8.1f\n", t_pip);
  std::printf("CQT filterbank construction             %8.1f\n", t_filterbank);
  std::printf(
      "  6 halvings, general resampy kernel    %8.1f  (audio::LibrosaResample, default lanes)\n",
      t_decimate_general);
  std::printf(
      "  6 halvings, 2:1 fast path (default)   %8.1f  (chroma::KaiserFastOctaveDecimator)\n",
      t_decimate);
  std::printf("CQT magnitude (halvings + responses)    %8.1f\n", t_cqt);
  std::printf("  responses only (halvings cached)      %8.1f\n", t_resp);
  std::printf("chroma_cens total (tuning+fb+CQT+CENS)  %8.1f\n", t_cens);
  std::printf("chroma_cens with the |STFT| shared      %8.1f  (features passes its STFT)\n",
              t_cens_shared);
  std::printf("tempo at 22050 (start_bpm)              %8.1f\n", t_tempo22);
  std::printf("beat_track at 15360 (tempo + DP)        %8.1f\n", t_beat);
  std::printf("chroma + beat part total                %8.1f  (%.1f with the |STFT| shared)\n",
              t_cens + t_tempo22 + t_beat, t_cens_shared + t_tempo22 + t_beat);
  return 0;
}
