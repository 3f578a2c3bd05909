#include "common/motion/motion.h"

#include <cmath>

#include "common/base/npy.h"
#include "common/motion/rotation.h"

namespace lodge::motion {
namespace {

std::string DimName(int d) {
  if (d < kRootOffset) return "contact " + std::to_string(d);
  if (d < kRotationOffset) return std::string("root ") + "xyz"[d - kRootOffset];
  const int r = d - kRotationOffset;
  return "joint " + std::to_string(r / 6) + " 6D component " + std::to_string(r % 6);
}

}  // namespace

Status ValidateMotion(const float* data, int64_t frames, const std::string& what) {
  if (frames <= 0) return InvalidArgumentError(what + ": motion has no frames");
  for (int64_t t = 0; t < frames; ++t)
    for (int d = 0; d < kMotionDims; ++d)
      if (!std::isfinite(data[t * kMotionDims + d]))
        return InvalidArgumentError(what + ": non-finite value (" +
                                    std::to_string(data[t * kMotionDims + d]) + ") at frame " +
                                    std::to_string(t) + ", dim " + std::to_string(d) + " (" +
                                    DimName(d) + ")");
  return OkStatus();
}

StatusOr<Motion> MotionFromArray(const float* data, int64_t frames, const std::string& what) {
  LODGE_RETURN_IF_ERROR(ValidateMotion(data, frames, what));
  Motion m;
  m.frames = frames;
  m.data.assign(data, data + frames * kMotionDims);
  return m;
}

StatusOr<Motion> LoadMotionNpy(const std::string& path) {
  LODGE_ASSIGN_OR_RETURN(NpyArray a, ReadNpy(path));
  if (a.dtype != NpyDtype::kFloat32 && a.dtype != NpyDtype::kFloat64)
    return InvalidArgumentError(path + ": motion must be float32 or float64, got " +
                                NpyDtypeDescr(a.dtype));
  const bool shape_ok = (a.shape.size() == 2 && a.shape[1] == kMotionDims) ||
                        (a.shape.size() == 3 && a.shape[0] == 1 && a.shape[2] == kMotionDims);
  if (!shape_ok)
    return InvalidArgumentError(path +
                                ": motion must have shape (T, 139) = [contact 4 | root 3 | "
                                "22 joints x 6D], got " +
                                a.ShapeString());
  const int64_t frames = a.shape[a.shape.size() - 2];
  const std::vector<float> v = a.ToFloat();
  return MotionFromArray(v.data(), frames, path);
}

void ApplyOutputRoundTrip(float* data, int64_t frames) {
  constexpr int kJoints = (kMotionDims - kRotationOffset) / 6;
  for (int64_t t = 0; t < frames; ++t)
    Rot6dRoundTrip(data + t * kMotionDims + kRotationOffset, kJoints);
}

}  // namespace lodge::motion
