#include "common/pipeline/job_record.h"

#include <nlohmann/json.hpp>

#include "common/diffusion/sampler_options.h"
#include "common/pipeline/genre.h"
#include "common/pipeline/numerics.h"
#include "common/random/noise.h"

namespace lodge::pipeline {
namespace {

constexpr int kMotionChannels = 139;  // docs/architecture.md: motion is (T, 139)
constexpr const char* kMotionLayout =
    "contact 4 | root x,y,z 3 | 22 joints x 6D 132 (official LODGE layout, unnormalized)";

nlohmann::json TextOrNull(const std::string& s) {
  return s.empty() ? nlohmann::json() : nlohmann::json(s);
}

nlohmann::json OutputsJson(const JobRecordOutputs& o) {
  return {{"exports", o.exports}, {"up", o.up}, {"video", o.video}};
}

nlohmann::json RunJson(const JobRecordRun& r) {
  nlohmann::json timings = nlohmann::json::object();
  for (const auto& [name, seconds] : r.timings_s) timings[name] = seconds;
  return {{"by", TextOrNull(r.by)},
          {"job_id", TextOrNull(r.job_id)},
          {"source", TextOrNull(r.source)},
          {"model_path", TextOrNull(r.model_path)},
          {"keyframes", TextOrNull(r.keyframes)},
          {"threads", r.threads > 0 ? nlohmann::json(r.threads) : nlohmann::json()},
          {"timings_s", timings}};
}

std::string Dump(const nlohmann::json& j) { return j.dump(2) + "\n"; }

}  // namespace

JobRecordPlan JobRecordPlan::Of(const SongPlan& plan) {
  return {plan.song_frames, plan.output_frames, plan.local_num, plan.global_num, plan.flag};
}

std::string JobRecordJson(const JobRecord& r) {
  const GenerateOptions& o = r.options;
  nlohmann::json j;
  j["format"] = kJobRecordFormat;
  j["format_version"] = kJobRecordVersion;
  j["lodge_version"] = LODGE_VERSION;
  j["song"] = r.song;
  j["motion"] = {{"file", r.song + ".npy"},
                 {"shape", {r.plan.output_frames, kMotionChannels}},
                 {"layout", kMotionLayout},
                 {"fps", r.fps}};
  j["model"] = {{"hash", r.model_hash}, {"untrained", r.untrained}, {"precision", r.precision}};
  if (r.untrained) j["warning"] = "random, untrained bundle: the output is not a dance";
  j["options"] = {{"compat", CompatModeName(o.mode)},
                  {"noise", random::NoiseGeneratorName(o.generator)},
                  {"seed", o.seed},
                  {"genre", o.genre},
                  {"genre_name", GenreName(o.genre)},
                  {"sampler", diffusion::SamplerKindName(o.local_sampler.kind)},
                  {"steps", r.local_steps},
                  {"global_steps", o.global_sampler.steps},
                  {"soft", o.local_sampler.soft},
                  {"guidance_weight", o.local_sampler.guidance_weight},
                  {"num_keyframes", o.keyframes.size()}};
  j["plan"] = {{"song_frames", r.plan.song_frames},
               {"output_frames", r.plan.output_frames},
               {"local_windows", r.plan.local_windows},
               {"global_windows", r.plan.global_windows},
               {"flag", r.plan.flag}};
  j["numerics"] = {{"canonical", r.numerics},
                   {"fingerprint", NumericsFingerprint(r.numerics)},
                   {"windows", r.window_numerics}};
  j["outputs"] = OutputsJson(r.outputs);
  j["run"] = RunJson(r.run);
  return Dump(j);
}

StatusOr<std::string> AmendJobRecord(const std::string& json, const JobRecordOutputs& outputs,
                                     const JobRecordRun* run, const std::string& what) {
  nlohmann::json j = nlohmann::json::parse(json, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object() || j.value("format", "") != kJobRecordFormat ||
      j.value("format_version", 0) != kJobRecordVersion) {
    return DataLossError(what + " is not a " + kJobRecordFormat + " record of version " +
                         std::to_string(kJobRecordVersion) + ": " + json.substr(0, 80));
  }
  j["outputs"] = OutputsJson(outputs);
  if (run != nullptr) j["run"] = RunJson(*run);
  return Dump(j);
}

}  // namespace lodge::pipeline
