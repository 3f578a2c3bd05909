#include "common/pipeline/model.h"

namespace lodge::pipeline {

StatusOr<std::shared_ptr<const LodgeModel>> LodgeModel::Load(const std::string& bundle_path,
                                                             nn::ops::Precision precision) {
  LODGE_ASSIGN_OR_RETURN(std::shared_ptr<const bundle::Bundle> b,
                         bundle::Bundle::Open(bundle_path));
  return FromBundle(std::move(b), precision);
}

StatusOr<std::shared_ptr<const LodgeModel>> LodgeModel::FromBundle(
    std::shared_ptr<const bundle::Bundle> b, nn::ops::Precision precision) {
  if (b == nullptr) return InvalidArgumentError("LodgeModel: null bundle");
  std::shared_ptr<LodgeModel> m(new LodgeModel());
  m->bundle_ = b;
  m->precision_ = precision;
  const bundle::BundleConfig& cfg = b->config();
  if (cfg.global.nfeats != cfg.local.nfeats || cfg.global.cond_dim != cfg.local.cond_dim)
    return InvalidArgumentError(b->path() +
                                ": global and local networks disagree on nfeats/cond_dim");
  if (cfg.global.seq_len != cfg.pipeline.global_window ||
      cfg.local.seq_len != cfg.pipeline.local_window)
    return InvalidArgumentError(b->path() + ": network seq_len differs from the pipeline windows");
  LODGE_ASSIGN_OR_RETURN(m->global_, nn::GlobalDecoder::Load(b, precision));
  LODGE_ASSIGN_OR_RETURN(m->local_, nn::LocalDecoder::Load(b, precision));
  LODGE_ASSIGN_OR_RETURN(m->global_schedule_,
                         diffusion::DiffusionSchedule::FromBundle(*b, "global"));
  LODGE_ASSIGN_OR_RETURN(m->local_schedule_, diffusion::DiffusionSchedule::FromBundle(*b, "local"));
  LODGE_ASSIGN_OR_RETURN(m->normalizer_, Normalizer::FromBundle(*b, cfg.local.nfeats));
  return std::shared_ptr<const LodgeModel>(std::move(m));
}

}  // namespace lodge::pipeline
