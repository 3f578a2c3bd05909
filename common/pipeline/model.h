// LodgeModel: everything `lodge generate` and a worker load once from a bundle and share between
// requests: the bundle (mapped), both networks, their diffusion schedules, the normalizer and the
// pipeline layout. Tensors read: see nn/models/{global,local}_decoder.h, diffusion/schedule.h
// (global.diffusion.*, local.diffusion.*) and normalizer.h (normalizer.scale_, normalizer.min_).
//
// Thread safety: immutable after Load; share one instance (shared_ptr<const LodgeModel>).
#ifndef LODGE_COMMON_PIPELINE_MODEL_H_
#define LODGE_COMMON_PIPELINE_MODEL_H_

#include <memory>
#include <string>

#include "common/base/status.h"
#include "common/bundle/bundle.h"
#include "common/diffusion/schedule.h"
#include "common/nn/models/global_decoder.h"
#include "common/nn/models/local_decoder.h"
#include "common/pipeline/normalizer.h"

namespace lodge::pipeline {

class LodgeModel {
 public:
  // precision: of the networks' GEMMs (nn::ops::Precision; kBf16 converts the weights at load).
  static StatusOr<std::shared_ptr<const LodgeModel>> Load(
      const std::string& bundle_path, nn::ops::Precision precision = nn::ops::Precision::kFp32);
  static StatusOr<std::shared_ptr<const LodgeModel>> FromBundle(
      std::shared_ptr<const bundle::Bundle> bundle,
      nn::ops::Precision precision = nn::ops::Precision::kFp32);

  const bundle::Bundle& bundle() const { return *bundle_; }
  const bundle::BundleConfig& config() const { return bundle_->config(); }
  const nn::GlobalDecoder& global_net() const { return *global_; }
  const nn::LocalDecoder& local_net() const { return *local_; }
  const diffusion::DiffusionSchedule& global_schedule() const { return global_schedule_; }
  const diffusion::DiffusionSchedule& local_schedule() const { return local_schedule_; }
  const Normalizer& normalizer() const { return normalizer_; }
  nn::ops::Precision precision() const { return precision_; }

 private:
  LodgeModel() = default;
  std::shared_ptr<const bundle::Bundle> bundle_;
  std::shared_ptr<const nn::GlobalDecoder> global_;
  std::shared_ptr<const nn::LocalDecoder> local_;
  diffusion::DiffusionSchedule global_schedule_, local_schedule_;
  Normalizer normalizer_;
  nn::ops::Precision precision_ = nn::ops::Precision::kFp32;
};

}  // namespace lodge::pipeline

#endif  // LODGE_COMMON_PIPELINE_MODEL_H_
