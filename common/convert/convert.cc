#include "common/convert/convert.h"

#include <chrono>
#include <ctime>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "common/base/logging.h"
#include "common/base/npy.h"
#include "common/base/sha256.h"
#include "common/bundle/config.h"
#include "common/bundle/tensor_names.h"
#include "common/convert/bundle_writer.h"
#include "common/convert/torch_file.h"
#include "common/convert/yaml_config.h"

namespace lodge::bundle {
namespace {

using nlohmann::json;
using pickle::Kind;
using pickle::Value;

constexpr char kNetworkPrefix[] = "DanceDecoder.";  // the non-EMA network (spec §2.4, §5)
constexpr char kBufferPrefix[] = "diffusion.";

struct NetworkSource {
  NetworkConfig config;
  std::map<std::string, std::vector<float>> tensors;  // bundle names
  json provenance;
};

const char* KindName(NetworkKind kind) {
  return kind == NetworkKind::kGlobal ? "global (DanceDecoder)" : "local (Refine_DanceDecoder)";
}
const char* FlagName(NetworkKind kind) {
  return kind == NetworkKind::kGlobal ? "--global" : "--local";
}

// The state_dict of a Lightning checkpoint.
StatusOr<const Value*> StateDict(const TorchFile& file) {
  const Value& root = file.root();
  if (root.kind != Kind::kDict) {
    return InvalidArgumentError(file.path() +
                                ": not a Lightning checkpoint (the pickled object "
                                "is a " +
                                root.Describe() + ", not a dict with a state_dict)");
  }
  const Value* sd = root.Find("state_dict");
  if (!sd || sd->kind != Kind::kDict) {
    return InvalidArgumentError(file.path() +
                                ": not a Lightning checkpoint (no 'state_dict' dict)");
  }
  return sd;
}

// Distinct integer indices i in keys "<prefix><i>.".
std::set<int> Indices(const std::map<std::string, const pickle::TensorRef*>& keys,
                      const std::string& prefix) {
  std::set<int> out;
  for (const auto& [k, t] : keys) {
    if (k.rfind(prefix, 0) != 0) continue;
    const size_t dot = k.find('.', prefix.size());
    const std::string idx = k.substr(prefix.size(), dot - prefix.size());
    if (!idx.empty() && idx.find_first_not_of("0123456789") == std::string::npos &&
        idx.size() < 6) {
      out.insert(std::stoi(idx));
    }
  }
  return out;
}

StatusOr<std::vector<int64_t>> ShapeOf(const std::map<std::string, const pickle::TensorRef*>& net,
                                       const std::string& key, size_t rank,
                                       const std::string& path) {
  const auto it = net.find(key);
  if (it == net.end()) {
    return InvalidArgumentError(path + ": checkpoint lacks tensor '" + kNetworkPrefix + key + "'");
  }
  if (it->second->size.size() != rank) {
    return InvalidArgumentError(path + ": tensor '" + kNetworkPrefix + key + "' has shape " +
                                ShapeToString(it->second->size) + ", expected rank " +
                                std::to_string(rank));
  }
  return it->second->size;
}

int ToInt(int64_t v) { return v > (1 << 30) ? -1 : static_cast<int>(v); }

// num_heads: hyper_parameters, else the training yaml beside the checkpoint, else 8.
int FindNumHeads(const TorchFile& file, NetworkKind kind, json* provenance) {
  if (const Value* hp = file.root().Find("hyper_parameters")) {
    const Value* v = hp->Find("num_heads");
    if (!v) {
      const Value* m = hp->Find("model");
      const Value* dd = m ? m->Find("DanceDecoder") : nullptr;
      const Value* params = dd ? dd->Find("params") : nullptr;
      v = params ? params->Find("num_heads") : nullptr;
    }
    if (v && v->kind == Kind::kInt && v->int_value > 0 && v->int_value < (1 << 20)) {
      (*provenance)["num_heads_from"] = "hyper_parameters";
      return static_cast<int>(v->int_value);
    }
  }
  const std::filesystem::path ckpt(file.path());
  const std::string yaml_name =
      kind == NetworkKind::kGlobal ? "global_train.yaml" : "local_train.yaml";
  for (const auto& dir : {ckpt.parent_path(), ckpt.parent_path().parent_path()}) {
    const std::string yaml = (dir / yaml_name).string();
    std::error_code ec;
    if (!std::filesystem::exists(yaml, ec)) continue;
    StatusOr<int> heads = ReadYamlInt(yaml, {"model", "DanceDecoder", "params", "num_heads"});
    if (heads.ok() && *heads > 0) {
      (*provenance)["num_heads_from"] = yaml;
      return *heads;
    }
    GetLogger("model")->warn("{}: {}", yaml, heads.status().ToString());
  }
  (*provenance)["num_heads_from"] = "default";
  GetLogger("model")->info("{}: num_heads not recorded; using the released default {}", file.path(),
                           kDefaultNumHeads);
  return kDefaultNumHeads;
}

StatusOr<NetworkSource> LoadNetwork(const std::string& path, NetworkKind kind) {
  if (path.empty()) return InvalidArgumentError(std::string(FlagName(kind)) + " is required");
  LODGE_ASSIGN_OR_RETURN(std::unique_ptr<TorchFile> file, TorchFile::Open(path));
  LODGE_ASSIGN_OR_RETURN(const Value* sd, StateDict(*file));

  std::map<std::string, const pickle::TensorRef*> net, buffers;
  for (const auto& [k, v] : sd->entries) {
    if (k->kind != Kind::kString) continue;
    const std::string& key = k->text;
    const bool is_net = key.rfind(kNetworkPrefix, 0) == 0;
    const bool is_buffer = key.rfind(kBufferPrefix, 0) == 0 &&
                           key.find('.', sizeof(kBufferPrefix) - 1) == std::string::npos;
    if (!is_net && !is_buffer) continue;
    if (v->kind != Kind::kTensor) {
      return InvalidArgumentError(path + ": state_dict['" + key + "'] is a " + v->Describe() +
                                  ", not a tensor");
    }
    (is_net
         ? net
         : buffers)[key.substr(is_net ? sizeof(kNetworkPrefix) - 1 : sizeof(kBufferPrefix) - 1)] =
        &v->tensor;
  }
  if (net.empty()) {
    return InvalidArgumentError(path + ": state_dict has no '" + kNetworkPrefix +
                                "*' tensors: not a LODGE checkpoint");
  }

  // Which network is it? The local one has the MappingNet and the refine tail.
  const bool looks_local =
      net.count("mapping.shared.0.weight") || net.count("refine_final_layer1.weight");
  const NetworkKind found = looks_local ? NetworkKind::kLocal : NetworkKind::kGlobal;
  if (found != kind) {
    return InvalidArgumentError(path + ": this is a " + KindName(found) +
                                " checkpoint, but it was given as " + FlagName(kind) +
                                " (expected a " + KindName(kind) + " checkpoint)");
  }

  // Dims from shapes.
  NetworkSource src;
  NetworkConfig& c = src.config;
  LODGE_ASSIGN_OR_RETURN(auto in_proj, ShapeOf(net, "input_projection.weight", 2, path));
  LODGE_ASSIGN_OR_RETURN(auto cond_proj, ShapeOf(net, "cond_projection.weight", 2, path));
  LODGE_ASSIGN_OR_RETURN(auto null_embed, ShapeOf(net, "null_cond_embed", 3, path));
  LODGE_ASSIGN_OR_RETURN(auto linear1, ShapeOf(net, "cond_encoder.0.linear1.weight", 2, path));
  c.latent_dim = ToInt(in_proj[0]);
  c.nfeats = ToInt(in_proj[1]);
  c.cond_dim = ToInt(cond_proj[1]);
  c.seq_len = ToInt(null_embed[1]);
  c.ff_size = ToInt(linear1[0]);
  c.num_encoder_layers = static_cast<int>(Indices(net, "cond_encoder.").size());
  c.num_layers = static_cast<int>(Indices(net, "seqTransDecoder.stack.").size());
  if (kind == NetworkKind::kLocal) {
    LODGE_ASSIGN_OR_RETURN(auto shared0, ShapeOf(net, "mapping.shared.0.weight", 2, path));
    LODGE_ASSIGN_OR_RETURN(auto refine_cond,
                           ShapeOf(net, "refine_cond_projection1.weight", 2, path));
    c.style_dim = ToInt(shared0[1]);
    c.refine_cond_dim = ToInt(refine_cond[1]);
    c.num_genres = static_cast<int>(Indices(net, "mapping.unshared.").size());
  } else {
    c.style_dim = c.refine_cond_dim = c.num_genres = 0;
  }
  c.num_heads = FindNumHeads(*file, kind, &src.provenance);
  if (c.latent_dim <= 0 || c.num_heads <= 0 || c.latent_dim % c.num_heads != 0) {
    return InvalidArgumentError(path + ": latent_dim " + std::to_string(c.latent_dim) +
                                " (from input_projection.weight) is not a multiple of num_heads " +
                                std::to_string(c.num_heads));
  }

  // Every tensor the inferred dims imply, with exactly that shape; nothing else.
  const std::vector<TensorSpec> specs = NetworkTensorSpecs(c, kind);
  std::set<std::string> wanted;
  for (const TensorSpec& s : specs) {
    wanted.insert(s.name);
    const auto it = net.find(s.name);
    if (it == net.end()) {
      return InvalidArgumentError(path + ": checkpoint lacks tensor '" + kNetworkPrefix + s.name +
                                  "' " + ShapeToString(s.shape) + " (a " + KindName(kind) +
                                  " with latent_dim " + std::to_string(c.latent_dim) + ", " +
                                  std::to_string(c.num_layers) + " decoder layers)");
    }
    if (it->second->size != s.shape) {
      return InvalidArgumentError(
          path + ": tensor '" + kNetworkPrefix + s.name + "' has shape " +
          ShapeToString(it->second->size) + ", expected " + ShapeToString(s.shape) +
          " (dims inferred from the other "
          "tensors: latent_dim " +
          std::to_string(c.latent_dim) + ", ff_size " + std::to_string(c.ff_size) + ")");
    }
  }
  for (const auto& [k, t] : net) {
    if (!wanted.count(k)) {
      return InvalidArgumentError(path + ": unexpected tensor '" + kNetworkPrefix + k + "' for a " +
                                  KindName(kind));
    }
  }
  const std::string prefix = std::string(NetworkPrefix(kind)) + ".";
  for (const TensorSpec& s : specs) {
    LODGE_ASSIGN_OR_RETURN(src.tensors[prefix + s.name],
                           file->ReadFloat32(*net.at(s.name), kNetworkPrefix + s.name));
  }
  for (const std::string& b : ScheduleBufferNames()) {
    const auto it = buffers.find(b);
    if (it == buffers.end()) {
      return InvalidArgumentError(path + ": checkpoint lacks the diffusion buffer '" +
                                  kBufferPrefix + b + "'");
    }
    if (it->second->size != std::vector<int64_t>{kScheduleSteps}) {
      return InvalidArgumentError(path + ": diffusion buffer '" + kBufferPrefix + b +
                                  "' has shape " + ShapeToString(it->second->size) + ", expected " +
                                  ShapeToString({kScheduleSteps}));
    }
    LODGE_ASSIGN_OR_RETURN(src.tensors[prefix + "diffusion." + b],
                           file->ReadFloat32(*it->second, kBufferPrefix + b));
  }
  return src;
}

Status LoadNormalizer(const std::string& path, int nfeats, BundleContents* out) {
  if (path.empty()) return InvalidArgumentError("--normalizer is required");
  LODGE_ASSIGN_OR_RETURN(std::unique_ptr<TorchFile> file, TorchFile::Open(path));
  const Value& root = file->root();
  const Value* scaler = root.kind == Kind::kObject ? root.Attribute("scaler") : nullptr;
  if (!scaler || scaler->kind != Kind::kObject) {
    return InvalidArgumentError(path +
                                ": not a LODGE Normalizer (expected a pickled "
                                "dld.data.utils.preprocess.Normalizer with a 'scaler', found a " +
                                root.Describe() + ")");
  }
  for (const std::string& field : NormalizerFieldNames()) {
    const Value* v = scaler->Attribute(field);
    if (!v || v->kind != Kind::kTensor) {
      return InvalidArgumentError(path + ": normalizer scaler has no tensor field '" + field + "'");
    }
    if (v->tensor.size != std::vector<int64_t>{nfeats}) {
      return InvalidArgumentError(path + ": normalizer field '" + field + "' has shape " +
                                  ShapeToString(v->tensor.size) + ", expected (" +
                                  std::to_string(nfeats) + ",)");
    }
    LODGE_ASSIGN_OR_RETURN(out->tensors["normalizer." + field],
                           file->ReadFloat32(v->tensor, field));
  }
  for (float s : out->tensors["normalizer.scale_"]) {
    if (!(s != 0.0f)) return InvalidArgumentError(path + ": normalizer scale_ holds a zero");
  }
  return OkStatus();
}

Status LoadSkeleton(const std::string& path, BundleContents* out) {
  LODGE_ASSIGN_OR_RETURN(NpyArray a, ReadNpy(path));
  if (a.shape != std::vector<int64_t>{kSkeletonJoints, 3}) {
    return InvalidArgumentError(path + ": rest joints have shape " + a.ShapeString() +
                                ", expected (" + std::to_string(kSkeletonJoints) + ", 3)");
  }
  if (a.dtype != NpyDtype::kFloat32 && a.dtype != NpyDtype::kFloat64) {
    return InvalidArgumentError(path + ": rest joints must be float32 or float64");
  }
  out->tensors[kSkeletonTensorName] = a.ToFloat();
  return OkStatus();
}

StatusOr<json> Source(const std::string& path) {
  LODGE_ASSIGN_OR_RETURN(std::string sha, Sha256HexOfFile(path));
  return json{{"file", std::filesystem::path(path).filename().string()}, {"sha256", sha}};
}

std::string UtcNow() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace

StatusOr<ConvertReport> ConvertCheckpoints(const ConvertOptions& options,
                                           const std::string& output) {
  if (output.empty()) return InvalidArgumentError("-o/--output is required");
  LODGE_ASSIGN_OR_RETURN(NetworkSource global,
                         LoadNetwork(options.global_checkpoint, NetworkKind::kGlobal));
  LODGE_ASSIGN_OR_RETURN(NetworkSource local,
                         LoadNetwork(options.local_checkpoint, NetworkKind::kLocal));
  BundleContents contents;
  contents.config.global = global.config;
  contents.config.local = local.config;
  contents.config.pipeline.global_window = global.config.seq_len;
  contents.config.pipeline.local_window = local.config.seq_len;
  if (global.config.nfeats != local.config.nfeats) {
    return InvalidArgumentError("the global checkpoint has " +
                                std::to_string(global.config.nfeats) + " motion dims, the local " +
                                std::to_string(local.config.nfeats));
  }
  if (Status s = ValidateConfig(contents.config); !s.ok()) {
    return s.WithContext("converting " + options.global_checkpoint + " and " +
                         options.local_checkpoint);
  }
  contents.tensors = std::move(global.tensors);
  contents.tensors.merge(local.tensors);
  LODGE_RETURN_IF_ERROR(LoadNormalizer(options.normalizer, global.config.nfeats, &contents));
  if (!options.skeleton.empty()) LODGE_RETURN_IF_ERROR(LoadSkeleton(options.skeleton, &contents));

  json prov;
  prov["converter"] = kConverterVersion;
  prov["date"] = UtcNow();
  LODGE_ASSIGN_OR_RETURN(prov["sources"]["global"], Source(options.global_checkpoint));
  LODGE_ASSIGN_OR_RETURN(prov["sources"]["local"], Source(options.local_checkpoint));
  LODGE_ASSIGN_OR_RETURN(prov["sources"]["normalizer"], Source(options.normalizer));
  if (!options.skeleton.empty()) {
    LODGE_ASSIGN_OR_RETURN(prov["sources"]["skeleton"], Source(options.skeleton));
  }
  prov["sources"]["global"]["num_heads_from"] = global.provenance["num_heads_from"];
  prov["sources"]["local"]["num_heads_from"] = local.provenance["num_heads_from"];
  prov["weights"] = "state_dict['DanceDecoder.*'] (not the EMA diffusion.master_model.*)";
  contents.provenance_json = prov.dump();
  contents.untrained = false;

  ConvertReport report;
  report.config = contents.config;
  report.num_tensors = static_cast<int>(contents.tensors.size());
  report.num_global =
      static_cast<int>(NetworkTensorSpecs(global.config, NetworkKind::kGlobal).size());
  report.num_local = static_cast<int>(NetworkTensorSpecs(local.config, NetworkKind::kLocal).size());
  LODGE_RETURN_IF_ERROR(WriteBundle(output, contents));
  return report;
}

}  // namespace lodge::bundle
