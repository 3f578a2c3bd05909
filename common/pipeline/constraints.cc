#include "common/pipeline/constraints.h"

#include <algorithm>
#include <string>

#include "common/motion/motion.h"
#include "common/motion/rotation.h"
#include "common/motion/skeleton.h"

namespace lodge::pipeline {

using motion::kMotionDims;
using motion::kRootOffset;
using motion::kRotationOffset;

void MirrorRows(const float* in, int rows, float* out) {
  constexpr int kJoints = motion::kNumBodyJoints;
  for (int r = 0; r < rows; ++r) {
    const float* x = in + static_cast<int64_t>(r) * kMotionDims;
    float* y = out + static_cast<int64_t>(r) * kMotionDims;
    float aa[kJoints][3];
    for (int j = 0; j < kJoints; ++j) motion::Rot6dToAxisAngle(x + kRotationOffset + 6 * j, aa[j]);
    for (int c = 0; c < 8; ++c) std::swap(aa[kRightChain[c]], aa[kLeftChain[c]]);
    for (int j = 0; j < kJoints; ++j) {
      aa[j][1] = -aa[j][1];
      aa[j][2] = -aa[j][2];
      motion::AxisAngleToRot6d(aa[j], y + kRotationOffset + 6 * j);
    }
    y[kRootOffset] = -x[kRootOffset];
    y[kRootOffset + 1] = x[kRootOffset + 1];
    y[kRootOffset + 2] = x[kRootOffset + 2];
    y[0] = x[1];
    y[1] = x[0];
    y[2] = x[3];
    y[3] = x[2];
  }
}

std::vector<int32_t> ConstrainedDims() {
  std::vector<int32_t> dims;
  for (int d = 0; d < motion::kContactDims; ++d) dims.push_back(d);
  for (int d = kRotationOffset; d < kMotionDims; ++d) dims.push_back(d);
  return dims;
}

StatusOr<diffusion::Constraint> BuildWindowConstraint(const Normalizer& normalizer, float* key,
                                                      int n) {
  if (n != kConstraintWindow)
    return UnimplementedError(
        "constraints: only the official 256-frame local window layout is implemented (got " +
        std::to_string(n) + ")");
  normalizer.Normalize(key, kKeyRows);
  // Root x/z of each hard cue relative to its first row (mocond_1 / mocond_2 edits, in place).
  for (int first : {0, kKeyRows - kHardCueRows}) {
    const float x0 = key[first * kMotionDims + kRootOffset],
                z0 = key[first * kMotionDims + kRootOffset + 2];
    for (int r = first; r < first + kHardCueRows; ++r) {
      key[r * kMotionDims + kRootOffset] -= x0;
      key[r * kMotionDims + kRootOffset + 2] -= z0;
    }
  }
  const float* mid = key + kHardCueRows * kMotionDims;
  constexpr int kMidRows = 2 * kPrimitiveRows;
  std::vector<float> mirrored(kMidRows * kMotionDims);
  MirrorRows(mid, kMidRows, mirrored.data());

  diffusion::Constraint c;
  c.frames = n;
  c.channels = kMotionDims;
  c.value.assign(static_cast<size_t>(n) * kMotionDims, 0.0f);
  auto put = [&](int row, const float* src, int rows) {
    std::copy(src, src + rows * kMotionDims,
              c.value.begin() + static_cast<int64_t>(row) * kMotionDims);
  };
  put(0, key, kHardCueRows);
  put(n - kHardCueRows, key + (kKeyRows - kHardCueRows) * kMotionDims, kHardCueRows);
  put(kSoftRowA, mid, kPrimitiveRows);
  put(kMirrorRowA, mirrored.data(), kPrimitiveRows);
  put(kSoftRowB, mid + kPrimitiveRows * kMotionDims, kPrimitiveRows);
  put(kMirrorRowB, mirrored.data() + kPrimitiveRows * kMotionDims, kPrimitiveRows);
  for (int r = 0; r < kHardCueRows; ++r) c.mask.hard_rows.push_back(r);
  for (int r = n - kHardCueRows; r < n; ++r) c.mask.hard_rows.push_back(r);
  for (int start : {kSoftRowA, kMirrorRowA, kSoftRowB, kMirrorRowB})
    for (int r = start; r < start + kPrimitiveRows; ++r) c.mask.soft_rows.push_back(r);
  c.mask.dims = ConstrainedDims();
  return c;
}

}  // namespace lodge::pipeline
