// The inpainting constraint of one window (spec §1.6, golden README: 40 rows x 136 dims), in a
// compact form: a value array plus (rows x dims) instead of the official dense float 0/1 mask.
//
// value: (frames, 139) row-major float32 in normalized space; only the masked entries matter.
// Masked entries are rows (hard_rows ∪ soft_rows) x dims. Hard rows are pasted after every
// non-final update (official: rows 0:4 and 252:256, `x[:, :4]` / `x[:, -4:]`; user keyframes);
// soft rows only while the soft threshold holds (official: 28-35, 60-67, 156-163, 188-195);
// pinned rows (keyframes) also after the last step.
// Pasting is a select: x = value where masked, x elsewhere, exactly what value*mask + (1-mask)*x
// gives for a 0/1 mask and finite x.
//
// Thread safety: value type.
#ifndef LODGE_COMMON_DIFFUSION_CONSTRAINT_H_
#define LODGE_COMMON_DIFFUSION_CONSTRAINT_H_

#include <cstdint>
#include <vector>

#include "common/base/status.h"

namespace lodge::diffusion {

struct ConstraintMask {
  std::vector<int32_t> hard_rows;  // sorted, unique, in [0, frames)
  std::vector<int32_t> soft_rows;  // sorted, unique, disjoint from hard_rows
  std::vector<int32_t> dims;       // sorted, unique, in [0, 139)
  // Not official: hard rows that are also pasted into the returned sample (user keyframes), so
  // a pinned frame is exact in the output. The official samplers return the last x0 unpasted.
  std::vector<int32_t> pinned_rows;  // sorted, unique, a subset of hard_rows
  bool empty() const { return dims.empty() || (hard_rows.empty() && soft_rows.empty()); }
  int64_t num_entries() const {
    return static_cast<int64_t>(hard_rows.size() + soft_rows.size()) *
           static_cast<int64_t>(dims.size());
  }
};

struct Constraint {
  int frames = 0;
  int channels = 0;
  std::vector<float> value;  // (frames, channels)
  ConstraintMask mask;
};

// InvalidArgument (naming `what`) for rows/dims out of range, unsorted/duplicate entries, hard and
// soft rows overlapping, a value of the wrong size or non-finite masked values.
Status ValidateConstraint(const Constraint& c, const char* what);

// The dense (frames, channels) 0/1 mask (as uint8), for comparison with official tensors.
std::vector<uint8_t> DenseMask(const ConstraintMask& mask, int frames, int channels);

// x[r, d] = value[r, d] for r in rows, d in dims.
void PasteRows(const std::vector<int32_t>& rows, const std::vector<int32_t>& dims,
               const float* value, int channels, float* x);

}  // namespace lodge::diffusion

#endif  // LODGE_COMMON_DIFFUSION_CONSTRAINT_H_
