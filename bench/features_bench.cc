// Benchmark (not a test): the 35-dim features of a 3-minute 44.1 kHz stereo song, end to end
// (decode + both loads + every block), as `lodge features` runs it. The song is the golden
// Revelation OGG decoded and looped to 180 s, written once as Ogg/Vorbis (libsndfile) to a
// temporary file, so decoding cost is realistic.
//
// Usage: features_bench [--repeats N] [--song PATH] [--write-song PATH]
// (--write-song writes the 3-minute test song to PATH and exits: a fixed input for profiling.)
// Prints the median wall time of N runs with 2 threads and with 1 thread, and a stage breakdown
// (single thread): decode, resample to 15360, resample to 22050, STFT+mel+dB+MFCC+onset,
// chroma_cens, tempo (22050) + beat track.
// Reference (golden/features/fullsong/summary.json timing_s): librosa 0.7.2 took 6.06 s for the
// 77.7 s song on the golden machine (loads 2.13 s + 2.07 s).
#include <sndfile.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <string>
#include <vector>

#include "common/audio/audio_file.h"
#include "common/audio/resample.h"
#include "common/beat/beat_track.h"
#include "common/beat/tempo.h"
#include "common/chroma/chroma_cens.h"
#include "common/features/music_features.h"
#include "common/features/onset.h"

namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a) {
  return std::chrono::duration<double>(Clock::now() - a).count();
}
double CpuSeconds(clockid_t id) {
  timespec ts;
  clock_gettime(id, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}
// Thread CPU time: robust on a shared, oversubscribed machine where wall time is not.
struct Stage {
  Clock::time_point wall = Clock::now();
  double cpu = CpuSeconds(CLOCK_THREAD_CPUTIME_ID);
  std::string Done() const {
    char b[64];
    std::snprintf(b, sizeof b, "%.3f (cpu %.3f)", Seconds(wall),
                  CpuSeconds(CLOCK_THREAD_CPUTIME_ID) - cpu);
    return b;
  }
};

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

[[noreturn]] void Die(const std::string& what) {
  std::fprintf(stderr, "features_bench: %s\n", what.c_str());
  std::exit(1);
}

std::string MakeSong(const std::string& source, const std::string& out_path, double seconds) {
  auto a = lodge::audio::DecodeFile(source);
  if (!a.ok()) Die(a.status().ToString());
  const int64_t want = static_cast<int64_t>(seconds * a->sample_rate);
  std::vector<float> looped(static_cast<size_t>(want * a->channels));
  for (int64_t i = 0; i < static_cast<int64_t>(looped.size()); ++i)
    looped[i] = a->samples[i % a->samples.size()];
  SF_INFO info{};
  info.samplerate = a->sample_rate;
  info.channels = a->channels;
  info.format = SF_FORMAT_OGG | SF_FORMAT_VORBIS;
  SNDFILE* f = sf_open(out_path.c_str(), SFM_WRITE, &info);
  if (!f) Die("cannot write " + out_path + ": " + sf_strerror(nullptr));
  // Small chunks: libvorbis' analysis buffer crashes on one huge write (libsndfile 1.2.0).
  constexpr int64_t kChunk = 4096;
  for (int64_t pos = 0; pos < want; pos += kChunk) {
    const int64_t n = std::min(kChunk, want - pos);
    if (sf_writef_float(f, looped.data() + pos * a->channels, n) != n)
      Die("short write to " + out_path);
  }
  sf_close(f);
  return out_path;
}

}  // namespace

int main(int argc, char** argv) {
  int repeats = 5;
  std::string song, write_song;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--repeats" && i + 1 < argc)
      repeats = std::max(1, std::atoi(argv[++i]));
    else if (a == "--song" && i + 1 < argc)
      song = argv[++i];
    else if (a == "--write-song" && i + 1 < argc)
      write_song = argv[++i];
    else
      Die("usage: features_bench [--repeats N] [--song PATH] [--write-song PATH]");
  }
  const std::string src =
      std::string(LODGE_TEST_DATA_DIR) + "/golden/features/fullsong/revelation/revelation.ogg";
  if (!write_song.empty()) {
    MakeSong(src, write_song, 180.0);
    return 0;
  }
  if (song.empty()) {
    song = (std::filesystem::temp_directory_path() /
            ("lodge_features_bench_" + std::to_string(::getpid()) + ".ogg"))
               .string();
    MakeSong(src, song, 180.0);
  }

  lodge::features::MusicFeatureOptions opt;
  for (int threads : {2, 1}) {
    opt.num_threads = threads;
    std::vector<double> t, cpu;
    int64_t frames = 0;
    for (int r = 0; r < repeats; ++r) {
      const auto t0 = Clock::now();
      const double c0 = CpuSeconds(CLOCK_PROCESS_CPUTIME_ID);
      auto f = lodge::features::ComputeMusicFeatures(song, opt);
      t.push_back(Seconds(t0));
      cpu.push_back(CpuSeconds(CLOCK_PROCESS_CPUTIME_ID) - c0);
      if (!f.ok()) Die(f.status().ToString());
      frames = f->num_frames();
    }
    std::printf(
        "end-to-end, %d thread(s): wall median %.3f s over %d runs (min %.3f), process CPU "
        "median %.3f s, %lld frames\n",
        threads, Median(t), repeats, *std::min_element(t.begin(), t.end()), Median(cpu),
        static_cast<long long>(frames));
  }

  // Stage breakdown, one thread, one run each: wall (thread CPU) seconds.
  Stage st;
  auto mono = lodge::audio::DecodeMono(song);
  if (!mono.ok()) Die(mono.status().ToString());
  const std::string t_decode = st.Done();
  st = Stage();
  auto y15 = lodge::audio::LibrosaResample(mono->samples.data(), mono->samples.size(),
                                           mono->sample_rate, 15360);
  const std::string t_r15 = st.Done();
  st = Stage();
  auto y22 = lodge::audio::LibrosaResample(mono->samples.data(), mono->samples.size(),
                                           mono->sample_rate, 22050);
  const std::string t_r22 = st.Done();
  if (!y15.ok() || !y22.ok()) Die("resample failed");
  st = Stage();
  auto env = lodge::features::OnsetStrength(*y15, 15360);
  const std::string t_onset = st.Done();
  st = Stage();
  auto chroma = lodge::chroma::ChromaCens(*y15, 15360, 512);
  const std::string t_chroma = st.Done();
  st = Stage();
  auto env22 = lodge::features::OnsetStrength(*y22, 22050);
  const std::string t_onset22 = st.Done();
  if (!env.ok() || !chroma.ok() || !env22.ok()) Die("stage failed");
  st = Stage();
  auto bpm = lodge::beat::EstimateTempo(*env22, 22050, 512, 120);
  const std::string t_tempo = st.Done();
  st = Stage();
  auto beats = lodge::beat::BeatTrack(*env, 15360, 512, bpm.ok() ? *bpm : 120, 100);
  const std::string t_beat = st.Done();
  std::printf(
      "stages, 1 thread, wall (thread CPU) s:\n  decode %s\n  resample->15360 %s\n"
      "  resample->22050 %s\n  onset_strength 15360 %s (MFCC shares its STFT)\n"
      "  chroma_cens %s\n  onset_strength 22050 %s\n  tempo 22050 %s\n  beat_track %s\n",
      t_decode.c_str(), t_r15.c_str(), t_r22.c_str(), t_onset.c_str(), t_chroma.c_str(),
      t_onset22.c_str(), t_tempo.c_str(), t_beat.c_str());
  if (song.find("lodge_features_bench_") != std::string::npos) std::filesystem::remove(song);
  return 0;
}
