// `lodge features <song> -o F.npy [--librosa-compat 0.7.2] [--start-bpm BPM] [--threads N]`
//
// Computes the (T, 35) music features of a song (features::ComputeMusicFeatures, librosa 0.7.2
// numbers), writes them as float32 .npy and a JSON sidecar next to it (F.json: tempo, beat and
// onset-peak frames, rates, duration, source file + SHA-256, librosa-compat version).
#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>

#include "cli/command.h"
#include "common/base/file_util.h"
#include "common/base/npy.h"
#include "common/base/sha256.h"
#include "common/features/music_features.h"

namespace lodge::cli {
namespace {

struct FeaturesArgs {
  std::string song;
  std::string output;
  std::string json_output;  // default: output with extension .json
  std::string librosa_compat = "0.7.2";
  double start_bpm = 0;
  int threads = 2;
};

// F.npy -> F.json; other names get ".json" appended.
std::string SidecarPath(const std::string& npy_path) {
  std::filesystem::path p(npy_path);
  if (p.extension() == ".npy") return p.replace_extension(".json").string();
  return npy_path + ".json";
}

Status RunFeatures(const FeaturesArgs& args) {
  LODGE_ASSIGN_OR_RETURN(features::LibrosaCompat compat,
                         features::ParseLibrosaCompat(args.librosa_compat));
  if (args.threads < 1) return InvalidArgumentError("--threads must be >= 1");
  if (args.start_bpm < 0) return InvalidArgumentError("--start-bpm must be > 0");
  features::MusicFeatureOptions options;
  options.compat = compat;
  options.start_bpm = args.start_bpm;
  options.num_threads = args.threads;
  LODGE_ASSIGN_OR_RETURN(std::string sha, Sha256HexOfFile(args.song));
  LODGE_ASSIGN_OR_RETURN(features::MusicFeatures f,
                         features::ComputeMusicFeatures(args.song, options));

  const MatrixRM feat = f.ToFloat32();
  LODGE_RETURN_IF_ERROR(WriteNpy(args.output, MakeNpyFloat32({feat.rows(), feat.cols()}, feat.data())));

  nlohmann::json j;
  j["format"] = "lodge-features";
  j["format_version"] = 1;
  j["librosa_compat"] = features::LibrosaCompatName(compat);
  j["features_file"] = std::filesystem::path(args.output).filename().string();
  j["shape"] = {feat.rows(), feat.cols()};
  j["dtype"] = "float32";
  j["columns"] = {{"onset_env", {features::kColOnsetEnv, features::kColOnsetEnv + 1}},
                  {"mfcc", {features::kColMfcc, features::kColChroma}},
                  {"chroma_cens", {features::kColChroma, features::kColPeak}},
                  {"onset_peak", {features::kColPeak, features::kColPeak + 1}},
                  {"beat", {features::kColBeat, features::kColBeat + 1}}};
  j["sample_rate"] = features::kSampleRate;
  j["hop_length"] = features::kHopLength;
  j["fps"] = features::kFps;
  j["num_frames"] = f.num_frames();
  j["num_samples"] = f.num_samples;
  j["duration_s"] = f.duration_s;
  j["tempo_bpm"] = f.tempo_bpm;
  j["start_bpm"] = f.start_bpm;
  j["start_bpm_source"] = f.start_bpm_source;
  j["beat_frames"] = f.beat_frames;
  j["peak_frames"] = f.peak_frames;
  j["source"] = {{"file", args.song},
                 {"sha256", sha},
                 {"native_sample_rate", f.native_sample_rate}};
  const std::string json_path = args.json_output.empty() ? SidecarPath(args.output) : args.json_output;
  return WriteFileAtomically(json_path, j.dump(1) + "\n");
}

}  // namespace

void RegisterFeaturesCommand(CLI::App& app) {
  auto args = std::make_shared<FeaturesArgs>();
  auto* cmd = app.add_subcommand(
      "features", "compute the (T, 35) LODGE music features of a song (librosa 0.7.2 numbers)");
  cmd->add_option("song", args->song, "audio file (WAV, FLAC, OGG/Vorbis, Opus, MP3, ...)")
      ->required();
  cmd->add_option("-o,--output", args->output, "output .npy, (T, 35) float32")->required();
  cmd->add_option("--json", args->json_output, "sidecar JSON path (default: output with .json)");
  cmd->add_option("--librosa-compat", args->librosa_compat,
                  "librosa version whose numbers to reproduce (only 0.7.2)")
      ->capture_default_str();
  cmd->add_option("--start-bpm", args->start_bpm,
                  "beat-tracker prior centre; default: AIST++ name rule, else tempo at 22050 Hz");
  cmd->add_option("--threads", args->threads, "threads (results do not depend on it)")
      ->capture_default_str();
  cmd->callback([args] {
    const Status s = RunFeatures(*args);
    if (!s.ok()) Fail("features", s);
  });
}

}  // namespace lodge::cli
