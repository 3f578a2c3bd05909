#include "common/pipeline/keyframes.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>

#include "common/base/file_util.h"
#include "common/motion/motion.h"
#include "common/motion/skeleton.h"

namespace lodge::pipeline {

using motion::kMotionDims;

std::vector<float> RestPose() {
  std::vector<float> p(kMotionDims, 0.0f);
  for (int c = 0; c < motion::kContactDims; ++c) p[static_cast<size_t>(c)] = 1.0f;
  for (int j = 0; j < motion::kNumBodyJoints; ++j) {
    p[static_cast<size_t>(motion::kRotationOffset + 6 * j)] = 1.0f;      // R00
    p[static_cast<size_t>(motion::kRotationOffset + 6 * j + 4)] = 1.0f;  // R11
  }
  return p;
}

namespace {

// |time * fps| above this is refused: 2^53, where doubles stop being exact integers.
constexpr double kMaxExactFrame = 9007199254740992.0;

StatusOr<std::vector<float>> PoseFromNpyRow(const std::string& spec, const std::string& base_dir,
                                            const std::string& where) {
  const size_t colon = spec.rfind(':');
  if (colon == std::string::npos || colon + 1 >= spec.size())
    return InvalidArgumentError(where + ": pose \"" + spec +
                                "\" is neither \"rest\" nor \"file.npy:row\"");
  std::string file = spec.substr(0, colon);
  int64_t row = 0;
  try {
    size_t used = 0;
    row = std::stoll(spec.substr(colon + 1), &used);
    if (used != spec.size() - colon - 1) throw std::invalid_argument("trailing");
  } catch (const std::exception&) {
    return InvalidArgumentError(where + ": bad row number in \"" + spec + "\"");
  }
  if (!std::filesystem::path(file).is_absolute())
    file = (std::filesystem::path(base_dir) / file).string();
  auto m = motion::LoadMotionNpy(file);
  if (!m.ok()) return m.status().WithContext(where);
  if (row < 0 || row >= m->frames)
    return OutOfRangeError(where + ": row " + std::to_string(row) + " outside " + file + " (" +
                           std::to_string(m->frames) + " frames)");
  return std::vector<float>(m->frame(row), m->frame(row) + kMotionDims);
}

}  // namespace

StatusOr<std::vector<Keyframe>> ParseKeyframes(const std::string& text, const std::string& base_dir,
                                               const std::string& name, int fps) {
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(text);
  } catch (const std::exception& e) {
    return InvalidArgumentError(name + ": not valid JSON: " + e.what());
  }
  if (!doc.is_object() || !doc.contains("keyframes") || !doc["keyframes"].is_array())
    return InvalidArgumentError(name + ": expected {\"keyframes\": [...]}");
  std::vector<Keyframe> out;
  int index = 0;
  for (const auto& k : doc["keyframes"]) {
    const std::string where = name + " keyframe #" + std::to_string(index++);
    if (!k.is_object()) return InvalidArgumentError(where + ": not an object");
    Keyframe kf;
    kf.source = where;
    const bool has_frame = k.contains("frame"), has_time = k.contains("time");
    if (has_frame == has_time)
      return InvalidArgumentError(where + ": give exactly one of \"frame\" or \"time\"");
    if (has_frame) {
      if (!k["frame"].is_number_integer())
        return InvalidArgumentError(where + ": \"frame\" must be an integer");
      kf.frame = k["frame"].get<int64_t>();
    } else {
      if (!k["time"].is_number() || !std::isfinite(k["time"].get<double>()))
        return InvalidArgumentError(where + ": \"time\" must be a number of seconds");
      // Bounded before llround (whose result is unspecified outside int64_t); any song frame
      // is far below 2^53.
      const double frame = k["time"].get<double>() * fps;
      if (std::fabs(frame) > kMaxExactFrame)
        return InvalidArgumentError(where + ": \"time\" is outside any song");
      kf.frame = static_cast<int64_t>(std::llround(frame));
    }
    if (!k.contains("pose")) return InvalidArgumentError(where + ": missing \"pose\"");
    const auto& pose = k["pose"];
    if (pose.is_string() && pose.get<std::string>() == "rest") {
      kf.pose = RestPose();
    } else if (pose.is_string()) {
      LODGE_ASSIGN_OR_RETURN(kf.pose, PoseFromNpyRow(pose.get<std::string>(), base_dir, where));
    } else if (pose.is_array()) {
      if (pose.size() != static_cast<size_t>(kMotionDims))
        return InvalidArgumentError(where + ": pose has " + std::to_string(pose.size()) +
                                    " numbers, expected 139");
      for (const auto& v : pose) {
        if (!v.is_number()) return InvalidArgumentError(where + ": pose entries must be numbers");
        // Range-checked in double: a float conversion of a value beyond FLT_MAX is undefined.
        const double x = v.get<double>();
        if (!std::isfinite(x) || std::fabs(x) > std::numeric_limits<float>::max())
          return InvalidArgumentError(where + ": pose contains a non-finite value");
        kf.pose.push_back(static_cast<float>(x));
      }
    } else {
      return InvalidArgumentError(where +
                                  ": \"pose\" must be \"rest\", \"file.npy:row\" or 139 numbers");
    }
    for (float v : kf.pose)
      if (!std::isfinite(v))
        return InvalidArgumentError(where + ": pose contains a non-finite value");
    out.push_back(std::move(kf));
  }
  return out;
}

StatusOr<std::vector<Keyframe>> LoadKeyframes(const std::string& path, int fps) {
  LODGE_ASSIGN_OR_RETURN(const std::string text, ReadFileString(path));
  return ParseKeyframes(text, std::filesystem::path(path).parent_path().string(), path, fps);
}

Status ValidateKeyframes(const SongPlan& plan, const std::vector<Keyframe>& keyframes) {
  for (const Keyframe& kf : keyframes) {
    if (kf.frame < 0 || kf.frame >= plan.output_frames) {
      std::string msg = kf.source + ": frame " + std::to_string(kf.frame) +
                        " is outside the song (frames 0.." +
                        std::to_string(plan.output_frames - 1) + ")";
      if (plan.mode == CompatMode::kOfficial && kf.frame >= 0 && kf.frame < plan.song_frames)
        msg += "; --compat official truncates the output to a multiple of " +
               std::to_string(plan.layout.local_window) + " frames";
      return OutOfRangeError(msg);
    }
    if (kf.pose.size() != static_cast<size_t>(kMotionDims))
      return InvalidArgumentError(kf.source + ": pose has " + std::to_string(kf.pose.size()) +
                                  " values, expected 139");
  }
  return OkStatus();
}

Status ApplyKeyframes(const SongPlan& plan, const Normalizer& normalizer,
                      const std::vector<Keyframe>& keyframes, std::vector<SegmentJob>& jobs) {
  LODGE_RETURN_IF_ERROR(ValidateKeyframes(plan, keyframes));
  const int64_t n = plan.layout.local_window;
  for (const Keyframe& kf : keyframes) {
    const int window = static_cast<int>(kf.frame / n);
    const int32_t row = static_cast<int32_t>(kf.frame % n);
    SegmentJob& job = jobs.at(static_cast<size_t>(window));
    diffusion::Constraint& c = job.constraint;
    std::vector<float> pose = kf.pose;
    normalizer.Normalize(pose.data(), 1);
    std::copy(pose.begin(), pose.end(), c.value.begin() + static_cast<int64_t>(row) * kMotionDims);
    auto& soft = c.mask.soft_rows;
    soft.erase(std::remove(soft.begin(), soft.end(), row), soft.end());
    for (auto* rows : {&c.mask.hard_rows, &c.mask.pinned_rows})
      if (!std::binary_search(rows->begin(), rows->end(), row))
        rows->insert(std::upper_bound(rows->begin(), rows->end(), row), row);
  }
  return OkStatus();
}

}  // namespace lodge::pipeline
