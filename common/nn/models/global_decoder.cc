#include "common/nn/models/global_decoder.h"

#include <utility>

namespace lodge::nn {

StatusOr<std::shared_ptr<const GlobalDecoder>> GlobalDecoder::Load(
    std::shared_ptr<const bundle::Bundle> bundle, ops::Precision precision) {
  if (bundle == nullptr) return InvalidArgumentError("GlobalDecoder::Load: null bundle");
  std::shared_ptr<GlobalDecoder> decoder(new GlobalDecoder());
  const bundle::Bundle& ref = *bundle;
  LODGE_RETURN_IF_ERROR(
      decoder->core_.Load(ref, DecoderCore::Kind::kGlobal, std::move(bundle), precision)
          .WithContext("loading the global network"));
  return std::shared_ptr<const GlobalDecoder>(std::move(decoder));
}

StatusOr<std::shared_ptr<const GlobalDecoder>> GlobalDecoder::Load(const bundle::Bundle& bundle,
                                                                   ops::Precision precision) {
  std::shared_ptr<GlobalDecoder> decoder(new GlobalDecoder());
  LODGE_RETURN_IF_ERROR(decoder->core_.Load(bundle, DecoderCore::Kind::kGlobal, nullptr, precision)
                            .WithContext("loading the global network"));
  return std::shared_ptr<const GlobalDecoder>(std::move(decoder));
}

}  // namespace lodge::nn
