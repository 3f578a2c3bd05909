#include "common/pipeline_wire/job_spec_check.h"

#include <vector>

#include "common/base/npy.h"
#include "common/pipeline/generate.h"
#include "common/pipeline/keyframes.h"
#include "common/pipeline/plan.h"
#include "common/pipeline_wire/keyframe_convert.h"

namespace lodge::transport {

Status CheckJobSpecFeatures(const v1::JobSpec& spec, const std::string& npy,
                            const bundle::PipelineConfig& layout, int cond_dim,
                            const std::string& what) {
  LODGE_ASSIGN_OR_RETURN(NpyArray a,
                         ParseNpy(reinterpret_cast<const uint8_t*>(npy.data()), npy.size(), what));
  if (a.shape.size() != 2) {
    return InvalidArgumentError(what + ": expected a (T, " + std::to_string(cond_dim) +
                                ") array, got " + a.ShapeString());
  }
  if (a.dtype != NpyDtype::kFloat32 && a.dtype != NpyDtype::kFloat64) {
    return InvalidArgumentError(what + ": expected float32 or float64 features");
  }
  const std::vector<float> f = a.ToFloat();
  LODGE_RETURN_IF_ERROR(
      pipeline::ValidateFeatures(f.data(), a.shape[0], static_cast<int>(a.shape[1]), cond_dim)
          .WithContext(what));
  pipeline::CompatMode mode = pipeline::CompatMode::kImproved;
  if (!spec.compat().empty()) {
    LODGE_ASSIGN_OR_RETURN(mode, pipeline::ParseCompatMode(spec.compat(), "job compat"));
  }
  StatusOr<pipeline::SongPlan> plan = pipeline::PlanSong(a.shape[0], layout, mode);
  if (!plan.ok()) return plan.status().WithContext(what);
  LODGE_ASSIGN_OR_RETURN(std::vector<pipeline::Keyframe> keyframes,
                         KeyframesFromProto(spec.keyframes()));
  return pipeline::ValidateKeyframes(*plan, keyframes).WithContext(what);
}

}  // namespace lodge::transport
