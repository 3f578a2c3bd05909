// A loaded model bundle: the one safetensors file `lodge convert` writes (format:
// docs/architecture.md, "The bundle"). It holds both LODGE networks, their diffusion schedule
// buffers, the motion normalizer and (optionally) the skeleton's rest joints.
//
// The file is memory-mapped; every tensor's dtype (F32), shape and byte range is checked at
// Open(), and the set of tensor names must equal the set the config implies (missing and
// unexpected tensors are both errors naming the tensor). Tensor views stay valid as long as the
// Bundle lives. A Bundle is immutable after Open() and safe to share between threads.
//
// Tensor names and shapes: common/bundle/tensor_names.h (`global.<key>` / `local.<key>` as in
// spec §2.4, `<net>.diffusion.<buffer>` (1000,), `normalizer.<field>` (139,), optional
// `skeleton.rest_joints` (55, 3)). Open() logs a warning (logger "model") for untrained bundles;
// CLI commands also warn when untrained() is true. Writers: bundle_writer.h (any contents),
// random_bundle.h (`lodge convert --random`), convert.h (`lodge convert`).
#ifndef LODGE_COMMON_BUNDLE_BUNDLE_H_
#define LODGE_COMMON_BUNDLE_BUNDLE_H_

#include <cstdint>
#include <initializer_list>
#include <memory>
#include <string>
#include <vector>

#include "common/base/status.h"

namespace lodge::bundle {

// Hyperparameters of one network (`global` or `local` in the bundle's config JSON).
struct NetworkConfig {
  int nfeats = 139;      // motion dims
  int latent_dim = 512;  // D
  int ff_size = 1024;    // feed-forward width
  int num_layers = 8;    // FiLM decoder layers (local: 9, spec §0.1)
  int num_heads = 8;
  int num_encoder_layers = 2;  // music encoder layers
  int cond_dim = 35;           // music feature dims
  int seq_len = 1024;          // music tokens (null_cond_embed length): global 1024, local 256
  int num_genres = 0;          // local only: 16
  int style_dim = 0;           // local only: 256 (MappingNet input noise)
  int refine_cond_dim = 0;     // local only: 48 (unused at inference, weights present)
};

// Layout of the two-stage pipeline (spec §1.4-1.6).
struct PipelineConfig {
  int global_window = 1024;     // N: music frames per global window
  int local_window = 256;       // n: frames per local window (segment)
  int primitive_len = 8;        // frames per global chunk
  int global_sample_len = 104;  // frames the global model generates per window (13 chunks)
  int fps = 30;
};

struct BundleConfig {
  NetworkConfig global;
  NetworkConfig local;
  PipelineConfig pipeline;
};

// A read-only view of one float32 tensor inside the mapped bundle.
struct ConstTensor {
  std::string name;
  std::vector<int64_t> shape;
  const float* data = nullptr;
  int64_t num_elements() const {
    int64_t n = 1;
    for (int64_t d : shape) n *= d;
    return n;
  }
};

class Bundle {
 public:
  static StatusOr<std::shared_ptr<const Bundle>> Open(const std::string& path);

  virtual ~Bundle() = default;
  virtual const BundleConfig& config() const = 0;
  // True for `lodge convert --random` bundles; every tool warns that the model is untrained.
  virtual bool untrained() const = 0;
  // Identifies the weights: SHA-256 (hex) of the whole bundle file, computed on first call
  // (thread-safe); workers report it in READY and the coordinator only dispatches to workers
  // whose hash equals its own.
  virtual const std::string& model_hash() const = 0;
  virtual const std::string& path() const = 0;
  // The raw `provenance` metadata JSON text.
  virtual const std::string& provenance() const = 0;

  virtual bool Has(const std::string& name) const = 0;
  // The tensor `name`, which must have exactly `shape`: NotFound or InvalidArgument naming the
  // tensor, the expected and the actual shape otherwise.
  virtual StatusOr<ConstTensor> Tensor(const std::string& name,
                                       std::initializer_list<int64_t> shape) const = 0;
  virtual StatusOr<ConstTensor> Tensor(const std::string& name,
                                       const std::vector<int64_t>& shape) const = 0;
  virtual std::vector<std::string> TensorNames() const = 0;
  // Tells the OS that the bytes [data, data + bytes) of a tensor will not be read for a while
  // (a network that converted them, e.g. to bf16): a file-mapped bundle drops those whole pages
  // from resident memory (they are read back from the file if touched again); in-memory bundles
  // keep them. Never changes what the tensor reads.
  virtual void ReleasePages(const void* data, size_t bytes) const {
    (void)data;
    (void)bytes;
  }
};

}  // namespace lodge::bundle

#endif  // LODGE_COMMON_BUNDLE_BUNDLE_H_
