// `lodge convert`: the official LODGE checkpoints -> one bundle file (docs/architecture.md,
// "The bundle"), in C++ without Python or torch.
//
// Inputs: the global and local Lightning checkpoints (torch.save zip archives, read by
// torch_checkpoint.h), Normalizer.pth (a pickled dld.data.utils.preprocess.Normalizer holding a
// MinMaxScaler) and optionally the rest joints smplx_neu_J_1.npy (55, 3).
//
// What is taken: `state_dict['DanceDecoder.<key>']` (NOT the EMA `diffusion.master_model.*`) as
// `global.<key>` / `local.<key>`, the 13 `diffusion.<buffer>` as `<net>.diffusion.<buffer>`,
// the normalizer's scale_/min_/data_min_/data_max_/data_range_ as `normalizer.<field>`, and
// the rest joints as `skeleton.rest_joints`. Values are copied bit for bit.
//
// Dims are inferred from shapes and cross-checked: latent_dim from input_projection.weight,
// nfeats from input_projection/final_layer, cond_dim from cond_projection, ff_size from
// linear1, seq_len from null_cond_embed, num_layers / num_encoder_layers / num_genres from the
// stack indices, style_dim / refine_cond_dim from mapping.shared.0 / refine_cond_projection1;
// (the released local yaml says num_layers 8 while its network has 9 decoder layers: the count
// always comes from the tensors); then every tensor must match the table those dims imply
// (tensor_names.h), and a global
// checkpoint must not hold local-only tensors and vice versa. num_heads is not visible in any
// shape: it is taken from the checkpoint's `hyper_parameters` (DanceDecoder num_heads) if
// present, else from the training yaml beside the checkpoint (`global_train.yaml` /
// `local_train.yaml`: model.DanceDecoder.params.num_heads), else the released default 8.
//
// Provenance metadata: each source's file name and SHA-256, where num_heads came from, the
// converter version and the UTC conversion date.
//
// Thread-safety: pure function (reads its inputs, writes `output`).
#ifndef LODGE_COMMON_CONVERT_CONVERT_H_
#define LODGE_COMMON_CONVERT_CONVERT_H_

#include <string>

#include "common/base/status.h"
#include "common/bundle/bundle.h"

namespace lodge::bundle {

inline constexpr char kConverterVersion[] = "lodge-convert 1";
inline constexpr int kDefaultNumHeads = 8;  // released configs (spec §2.2)

struct ConvertOptions {
  std::string global_checkpoint;
  std::string local_checkpoint;
  std::string normalizer;
  std::string skeleton;  // empty: none
};

struct ConvertReport {
  BundleConfig config;
  int num_tensors = 0;  // in the bundle
  int num_global = 0;   // network tensors
  int num_local = 0;
};

StatusOr<ConvertReport> ConvertCheckpoints(const ConvertOptions& options,
                                           const std::string& output);

}  // namespace lodge::bundle

#endif  // LODGE_COMMON_CONVERT_CONVERT_H_
