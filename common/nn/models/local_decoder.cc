#include "common/nn/models/local_decoder.h"

#include <utility>

namespace lodge::nn {

StatusOr<std::shared_ptr<const LocalDecoder>> LocalDecoder::Load(
    std::shared_ptr<const bundle::Bundle> bundle, ops::Precision precision) {
  if (bundle == nullptr) return InvalidArgumentError("LocalDecoder::Load: null bundle");
  std::shared_ptr<LocalDecoder> decoder(new LocalDecoder());
  const bundle::Bundle& ref = *bundle;
  LODGE_RETURN_IF_ERROR(
      decoder->core_.Load(ref, DecoderCore::Kind::kLocal, std::move(bundle), precision)
          .WithContext("loading the local network"));
  return std::shared_ptr<const LocalDecoder>(std::move(decoder));
}

StatusOr<std::shared_ptr<const LocalDecoder>> LocalDecoder::Load(const bundle::Bundle& bundle,
                                                                 ops::Precision precision) {
  std::shared_ptr<LocalDecoder> decoder(new LocalDecoder());
  LODGE_RETURN_IF_ERROR(decoder->core_.Load(bundle, DecoderCore::Kind::kLocal, nullptr, precision)
                            .WithContext("loading the local network"));
  return std::shared_ptr<const LocalDecoder>(std::move(decoder));
}

}  // namespace lodge::nn
