#include "common/bundle/convert.h"

namespace lodge::bundle {

StatusOr<ConvertReport> ConvertCheckpoints(const ConvertOptions&, const std::string&) {
  return UnimplementedError("checkpoint conversion is not built yet (use --random)");
}

}  // namespace lodge::bundle
