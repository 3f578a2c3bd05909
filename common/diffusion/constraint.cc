#include "common/diffusion/constraint.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace lodge::diffusion {
namespace {

Status CheckIndexList(const std::vector<int32_t>& v, int limit, const std::string& what) {
  for (size_t i = 0; i < v.size(); ++i) {
    if (v[i] < 0 || v[i] >= limit)
      return InvalidArgumentError(what + ": index " + std::to_string(v[i]) + " outside [0, " +
                                  std::to_string(limit) + ")");
    if (i > 0 && v[i] <= v[i - 1])
      return InvalidArgumentError(what + ": indices not sorted and unique");
  }
  return OkStatus();
}

}  // namespace

Status ValidateConstraint(const Constraint& c, const char* what) {
  const std::string w(what);
  if (c.frames <= 0 || c.channels <= 0) return InvalidArgumentError(w + ": empty window");
  if (c.value.size() != static_cast<size_t>(c.frames) * static_cast<size_t>(c.channels))
    return InvalidArgumentError(w + ": value has " + std::to_string(c.value.size()) +
                                " floats, expected " + std::to_string(c.frames) + "x" +
                                std::to_string(c.channels));
  LODGE_RETURN_IF_ERROR(CheckIndexList(c.mask.hard_rows, c.frames, w + " hard rows"));
  LODGE_RETURN_IF_ERROR(CheckIndexList(c.mask.soft_rows, c.frames, w + " soft rows"));
  LODGE_RETURN_IF_ERROR(CheckIndexList(c.mask.dims, c.channels, w + " dims"));
  LODGE_RETURN_IF_ERROR(CheckIndexList(c.mask.pinned_rows, c.frames, w + " pinned rows"));
  for (int32_t r : c.mask.pinned_rows)
    if (!std::binary_search(c.mask.hard_rows.begin(), c.mask.hard_rows.end(), r))
      return InvalidArgumentError(w + ": pinned row " + std::to_string(r) + " is not a hard row");
  for (int32_t r : c.mask.hard_rows)
    if (std::binary_search(c.mask.soft_rows.begin(), c.mask.soft_rows.end(), r))
      return InvalidArgumentError(w + ": row " + std::to_string(r) + " is both hard and soft");
  for (const auto* rows : {&c.mask.hard_rows, &c.mask.soft_rows})
    for (int32_t r : *rows)
      for (int32_t d : c.mask.dims)
        if (!std::isfinite(c.value[static_cast<size_t>(r) * c.channels + d]))
          return InvalidArgumentError(w + ": non-finite value at row " + std::to_string(r) +
                                      ", dim " + std::to_string(d));
  return OkStatus();
}

std::vector<uint8_t> DenseMask(const ConstraintMask& mask, int frames, int channels) {
  std::vector<uint8_t> m(static_cast<size_t>(frames) * channels, 0);
  for (const auto* rows : {&mask.hard_rows, &mask.soft_rows})
    for (int32_t r : *rows)
      for (int32_t d : mask.dims) m[static_cast<size_t>(r) * channels + d] = 1;
  return m;
}

void PasteRows(const std::vector<int32_t>& rows, const std::vector<int32_t>& dims,
               const float* value, int channels, float* x) {
  for (int32_t r : rows) {
    const int64_t base = int64_t{r} * channels;
    for (int32_t d : dims) x[base + d] = value[base + d];
  }
}

}  // namespace lodge::diffusion
