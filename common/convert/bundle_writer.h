// Writing a bundle file (format: docs/architecture.md, "The bundle"). The writer checks the
// tensors against the tensor-name table of the config before anything is written, so it never
// produces a file Bundle::Open would reject: every required tensor present with the table's
// element count, nothing unexpected, no NaN/Inf in the network weights (schedule buffers are
// finite by construction; log(0)-style values would be rejected too).
//
// Thread-safety: pure function.
#ifndef LODGE_COMMON_CONVERT_BUNDLE_WRITER_H_
#define LODGE_COMMON_CONVERT_BUNDLE_WRITER_H_

#include <map>
#include <string>
#include <vector>

#include "common/base/status.h"
#include "common/bundle/bundle.h"

namespace lodge::bundle {

struct BundleContents {
  BundleConfig config;
  // Full bundle names (`global.<key>`, `local.diffusion.betas`, `normalizer.scale_`, ...) ->
  // row-major float32 values; shapes come from the tensor-name table.
  std::map<std::string, std::vector<float>> tensors;
  std::string provenance_json = "{}";
  bool untrained = false;
};

// Writes atomically. InvalidArgument naming the tensor if the contents do not match the table.
Status WriteBundle(const std::string& path, const BundleContents& contents);

}  // namespace lodge::bundle

#endif  // LODGE_COMMON_CONVERT_BUNDLE_WRITER_H_
