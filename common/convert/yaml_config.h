// Reads one integer out of a LODGE training yaml (`global_train.yaml` / `local_train.yaml`, the
// full OmegaConf dump that sits beside the released checkpoints) with libyaml: the value at a
// mapping path such as {"model", "DanceDecoder", "params", "num_heads"}. Used by the converter
// for num_heads, which no tensor shape reveals.
//
// Thread-safety: pure function.
#ifndef LODGE_COMMON_CONVERT_YAML_CONFIG_H_
#define LODGE_COMMON_CONVERT_YAML_CONFIG_H_

#include <string>
#include <vector>

#include "common/base/status.h"

namespace lodge::bundle {

// NotFound if the file or the path does not exist; InvalidArgument (naming the file and the
// dotted path) if the value is not a plain integer; DataLoss if the yaml does not parse.
StatusOr<int> ReadYamlInt(const std::string& path, const std::vector<std::string>& keys);

}  // namespace lodge::bundle

#endif  // LODGE_COMMON_CONVERT_YAML_CONFIG_H_
