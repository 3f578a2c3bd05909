// `lodge features <song> -o F.npy [--sidecar F.json] [--json] [--librosa-compat 0.7.2]
//                 [--start-bpm BPM] [--threads N]`
//
// Computes the (T, 35) music features of a song (features::ComputeMusicFeatures, librosa 0.7.2
// numbers), writes them as float32 .npy and a JSON sidecar next to it (F.json: tempo, beat and
// onset-peak frames, rates, duration, source file + SHA-256, librosa-compat version). Prints a
// one-line summary, or with --json (a switch, as everywhere) the sidecar JSON.
// `--json PATH` was the sidecar path before --sidecar: that spelling is an error naming it.
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli/command.h"
#include "cli/flag_conventions.h"
#include "common/base/file_util.h"
#include "common/base/npy.h"
#include "common/base/sha256.h"
#include "common/features/music_features.h"

namespace lodge::cli {
namespace {

struct FeaturesArgs {
  std::string song;
  std::string output;
  std::string json_output;         // --sidecar; default: output with extension .json
  bool json = false;               // print the sidecar to stdout instead of the summary
  std::vector<std::string> extra;  // a path after --json: the old spelling of --sidecar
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
  if (!args.extra.empty()) {
    return InvalidArgumentError(
        args.json ? "--json is a switch now (prints the sidecar JSON); write the sidecar "
                    "to a path with --sidecar " +
                        args.extra[0]
                  : "unexpected argument " + args.extra[0]);
  }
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
  LODGE_RETURN_IF_ERROR(
      WriteNpy(args.output, MakeNpyFloat32({feat.rows(), feat.cols()}, feat.data())));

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
  j["source"] = {
      {"file", args.song}, {"sha256", sha}, {"native_sample_rate", f.native_sample_rate}};
  const std::string json_path =
      args.json_output.empty() ? SidecarPath(args.output) : args.json_output;
  LODGE_RETURN_IF_ERROR(WriteFileAtomically(json_path, j.dump(1) + "\n"));
  if (args.json) {
    std::printf("%s\n", j.dump(1).c_str());
    return OkStatus();
  }
  std::printf(
      "%s: %lld x %d features (%.2f s at %d fps), tempo %.2f BPM, %zu beats, %zu onset peaks; %s\n",
      args.output.c_str(), static_cast<long long>(feat.rows()), features::kFeatureDim, f.duration_s,
      features::kFps, f.tempo_bpm, f.beat_frames.size(), f.peak_frames.size(), json_path.c_str());
  return OkStatus();
}

}  // namespace

void RegisterFeaturesCommand(CLI::App& app) {
  auto args = std::make_shared<FeaturesArgs>();
  auto* cmd = app.add_subcommand(
      "features", "compute the (T, 35) LODGE music features of a song (librosa 0.7.2 numbers)");
  cmd->group(kCommandsLocal);
  cmd->add_option("song", args->song, "audio file (WAV, FLAC, OGG/Vorbis, Opus, MP3, ...)")
      ->required()
      ->group(kGroupInput);
  // Hidden: catches the path of the old `--json PATH` for a clear message.
  cmd->add_option("extra", args->extra, "")->group("");
  cmd->add_option("-o,--output", args->output, "output .npy, (T, 35) float32")
      ->required()
      ->group(kGroupOutputs);
  cmd->add_option("--sidecar", args->json_output,
                  "sidecar JSON path (default: the output with .json)")
      ->group(kGroupOutputs);
  cmd->add_flag("--json", args->json, "print the sidecar JSON instead of the summary line")
      ->group(kGroupOutputs);
  cmd->add_option("--librosa-compat", args->librosa_compat,
                  "librosa version whose numbers to reproduce")
      ->check(CLI::IsMember({"0.7.2"}))
      ->capture_default_str()
      ->group(kGroupAnalysis);
  cmd->add_option("--start-bpm", args->start_bpm,
                  "beat-tracker prior centre; default: AIST++ name rule, else tempo at 22050 Hz")
      ->check(CLI::NonNegativeNumber)
      ->group(kGroupAnalysis);
  cmd->add_option("--threads", args->threads, "threads (results do not depend on it)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber)
      ->group(kGroupAnalysis);
  cmd->callback([args] {
    const Status s = RunFeatures(*args);
    if (!s.ok()) Fail("features", s);
  });
}

}  // namespace lodge::cli
