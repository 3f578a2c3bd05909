// Local-window constraints from the global key motions (spec §1.5-1.6; golden README: the mask
// is 40 rows x 136 dims), exactly as Local_Module.render_sample builds them for n = 256:
//
//   O (24, 139) key rows, unnormalized -> Normalize in place (clip)                [official]
//   h1 = O[0:4], h2 = O[20:24]: root x (dim 4) and z (dim 6) made relative to the block's first
//        row (in place; no effect on the sample since dims 4-6 are unmasked)
//   mid = O[4:20]; Mmid = Mirror(mid) computed on the NORMALIZED values (the official quirk):
//        6D of the 22 joints -> axis-angle (pytorch3d 0.3.0), swap left/right chains, negate the
//        y and z axis-angle components, -> 6D; root (-x, y, z); contacts (c1, c0, c3, c2)
//   value rows: 0:4 h1 | 28:36 mid[0:8] | 60:68 Mmid[0:8] | 156:164 mid[8:16] | 188:196 Mmid[8:16]
//               | 252:256 h2; zeros elsewhere
//   mask: hard rows 0-3, 252-255 (pasted every step), soft rows 28-35, 60-67, 156-163, 188-195,
//         dims 0-3 and 7-138 (root translation never constrained).
//
// Keyframes (keyframes.h) are added as extra hard rows on the same dims.
//
// Thread safety: pure functions.
#ifndef LODGE_COMMON_PIPELINE_CONSTRAINTS_H_
#define LODGE_COMMON_PIPELINE_CONSTRAINTS_H_

#include <vector>

#include "common/base/status.h"
#include "common/diffusion/constraint.h"
#include "common/pipeline/normalizer.h"

namespace lodge::pipeline {

// The official 256-frame layout (Local_Module.render_sample, `cond.shape[1] == 256` branch).
inline constexpr int kConstraintWindow = 256;
inline constexpr int kKeyRows = 24;       // rows of global output handed to one local window
inline constexpr int kHardCueRows = 4;    // h1 = key rows 0:4, h2 = key rows 20:24
inline constexpr int kPrimitiveRows = 8;  // one soft primitive
inline constexpr int kSoftRowA = 28;      // mid[0:8]
inline constexpr int kMirrorRowA = 60;    // Mmid[0:8]
inline constexpr int kSoftRowB = 156;     // mid[8:16]
inline constexpr int kMirrorRowB = 188;   // Mmid[8:16]

// Swapped by the Mirror (infer_lodge.py swap_left_right, 22-joint case).
inline constexpr int kRightChain[8] = {2, 5, 8, 11, 14, 17, 19, 21};
inline constexpr int kLeftChain[8] = {1, 4, 7, 10, 13, 16, 18, 20};

// The Mirror of `rows` frames (rows, 139) in place of `out` (rows, 139): see the file comment.
void MirrorRows(const float* in, int rows, float* out);

// The masked dims: contacts 0-3 and rotations 7-138.
std::vector<int32_t> ConstrainedDims();

// Builds the constraint of one 256-frame window from its 24 key rows. `key_rows` (24, 139) is
// normalized and edited in place exactly as the official code does (the golden
// key_motions_after_render_sample). Unimplemented for window lengths other than 256.
StatusOr<diffusion::Constraint> BuildWindowConstraint(const Normalizer& normalizer, float* key_rows,
                                                      int window_frames);

}  // namespace lodge::pipeline

#endif  // LODGE_COMMON_PIPELINE_CONSTRAINTS_H_
