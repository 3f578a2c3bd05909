#include "common/bundle/config.h"

#include <nlohmann/json.hpp>

namespace lodge::bundle {
namespace {

using nlohmann::json;

json NetworkToJson(const NetworkConfig& n, bool local) {
  json j = {{"nfeats", n.nfeats},       {"latent_dim", n.latent_dim},
            {"ff_size", n.ff_size},     {"num_layers", n.num_layers},
            {"num_heads", n.num_heads}, {"num_encoder_layers", n.num_encoder_layers},
            {"cond_dim", n.cond_dim},   {"seq_len", n.seq_len}};
  if (local) {
    j["num_genres"] = n.num_genres;
    j["style_dim"] = n.style_dim;
    j["refine_cond_dim"] = n.refine_cond_dim;
  }
  return j;
}

Status ReadInt(const json& object, const std::string& where, const char* key, bool required,
               int* out) {
  const auto it = object.find(key);
  if (it == object.end()) {
    if (!required) return OkStatus();
    return InvalidArgumentError("bundle config: missing field " + where + "." + key);
  }
  if (!it->is_number_integer()) {
    return InvalidArgumentError("bundle config: field " + where + "." + key + " is not an integer");
  }
  const auto v = it->get<int64_t>();
  if (v < 0 || v > (int64_t{1} << 30)) {
    return InvalidArgumentError("bundle config: field " + where + "." + key + " = " +
                                std::to_string(v) + " is out of range");
  }
  *out = static_cast<int>(v);
  return OkStatus();
}

Status NetworkFromJson(const json& j, const std::string& where, bool local, NetworkConfig* n) {
  if (!j.is_object()) return InvalidArgumentError("bundle config: " + where + " is not an object");
  LODGE_RETURN_IF_ERROR(ReadInt(j, where, "nfeats", true, &n->nfeats));
  LODGE_RETURN_IF_ERROR(ReadInt(j, where, "latent_dim", true, &n->latent_dim));
  LODGE_RETURN_IF_ERROR(ReadInt(j, where, "ff_size", true, &n->ff_size));
  LODGE_RETURN_IF_ERROR(ReadInt(j, where, "num_layers", true, &n->num_layers));
  LODGE_RETURN_IF_ERROR(ReadInt(j, where, "num_heads", true, &n->num_heads));
  LODGE_RETURN_IF_ERROR(ReadInt(j, where, "num_encoder_layers", true, &n->num_encoder_layers));
  LODGE_RETURN_IF_ERROR(ReadInt(j, where, "cond_dim", true, &n->cond_dim));
  LODGE_RETURN_IF_ERROR(ReadInt(j, where, "seq_len", true, &n->seq_len));
  n->num_genres = n->style_dim = n->refine_cond_dim = 0;
  LODGE_RETURN_IF_ERROR(ReadInt(j, where, "num_genres", local, &n->num_genres));
  LODGE_RETURN_IF_ERROR(ReadInt(j, where, "style_dim", local, &n->style_dim));
  LODGE_RETURN_IF_ERROR(ReadInt(j, where, "refine_cond_dim", local, &n->refine_cond_dim));
  return OkStatus();
}

Status CheckPositive(const std::string& field, int v) {
  if (v <= 0) {
    return InvalidArgumentError("bundle config: " + field + " = " + std::to_string(v) +
                                " must be positive");
  }
  return OkStatus();
}

Status ValidateNetwork(const NetworkConfig& n, const std::string& where, bool local) {
  LODGE_RETURN_IF_ERROR(CheckPositive(where + ".nfeats", n.nfeats));
  LODGE_RETURN_IF_ERROR(CheckPositive(where + ".latent_dim", n.latent_dim));
  LODGE_RETURN_IF_ERROR(CheckPositive(where + ".ff_size", n.ff_size));
  LODGE_RETURN_IF_ERROR(CheckPositive(where + ".num_layers", n.num_layers));
  LODGE_RETURN_IF_ERROR(CheckPositive(where + ".num_heads", n.num_heads));
  LODGE_RETURN_IF_ERROR(CheckPositive(where + ".num_encoder_layers", n.num_encoder_layers));
  LODGE_RETURN_IF_ERROR(CheckPositive(where + ".cond_dim", n.cond_dim));
  LODGE_RETURN_IF_ERROR(CheckPositive(where + ".seq_len", n.seq_len));
  if (n.latent_dim % n.num_heads != 0) {
    return InvalidArgumentError("bundle config: " + where + ".latent_dim " +
                                std::to_string(n.latent_dim) + " is not a multiple of num_heads " +
                                std::to_string(n.num_heads));
  }
  if (n.latent_dim % 2 != 0) {
    return InvalidArgumentError("bundle config: " + where + ".latent_dim " +
                                std::to_string(n.latent_dim) + " must be even (rotary pairs)");
  }
  if (local) {
    LODGE_RETURN_IF_ERROR(CheckPositive(where + ".num_genres", n.num_genres));
    LODGE_RETURN_IF_ERROR(CheckPositive(where + ".style_dim", n.style_dim));
    LODGE_RETURN_IF_ERROR(CheckPositive(where + ".refine_cond_dim", n.refine_cond_dim));
  } else if (n.num_genres != 0 || n.style_dim != 0 || n.refine_cond_dim != 0) {
    return InvalidArgumentError("bundle config: " + where +
                                " has local-only fields (num_genres/style_dim/refine_cond_dim)");
  }
  return OkStatus();
}

}  // namespace

StatusOr<Preset> ParsePreset(const std::string& text) {
  if (text == "tiny") return Preset::kTiny;
  if (text == "full") return Preset::kFull;
  return InvalidArgumentError("unknown preset '" + text + "' (expected tiny or full)");
}

BundleConfig PresetConfig(Preset preset) {
  BundleConfig c;
  // Released networks (spec §2.2, §2.3; docs/architecture.md config JSON).
  c.global = NetworkConfig{};  // 139, 512, 1024, 8 layers, 8 heads, 2 enc, 35, seq 1024
  c.local = NetworkConfig{};
  c.local.num_layers = 9;   // seqTransDecoder.stack.0..8 (spec §0.1, §2.3b)
  c.local.seq_len = 256;    // FINEDANCE.full_seq_len of the released local model (spec §2.3)
  c.local.num_genres = 16;  // GENRE_NUM
  c.local.style_dim = 256;  // MappingNet(256, latent_dim, 16)
  c.local.refine_cond_dim = 48;
  if (preset == Preset::kTiny) {
    // ../shared/golden/README.md "Tiny models".
    for (NetworkConfig* n : {&c.global, &c.local}) {
      n->latent_dim = 64;
      n->ff_size = 128;
      n->num_heads = 4;
    }
  }
  return c;
}

Status ValidateConfig(const BundleConfig& c) {
  LODGE_RETURN_IF_ERROR(ValidateNetwork(c.global, "global", /*local=*/false));
  LODGE_RETURN_IF_ERROR(ValidateNetwork(c.local, "local", /*local=*/true));
  const PipelineConfig& p = c.pipeline;
  LODGE_RETURN_IF_ERROR(CheckPositive("pipeline.global_window", p.global_window));
  LODGE_RETURN_IF_ERROR(CheckPositive("pipeline.local_window", p.local_window));
  LODGE_RETURN_IF_ERROR(CheckPositive("pipeline.primitive_len", p.primitive_len));
  LODGE_RETURN_IF_ERROR(CheckPositive("pipeline.global_sample_len", p.global_sample_len));
  LODGE_RETURN_IF_ERROR(CheckPositive("pipeline.fps", p.fps));
  if (p.global_sample_len % p.primitive_len != 0) {
    return InvalidArgumentError(
        "bundle config: pipeline.global_sample_len " + std::to_string(p.global_sample_len) +
        " is not a multiple of primitive_len " + std::to_string(p.primitive_len));
  }
  if (p.global_window != c.global.seq_len) {
    return InvalidArgumentError("bundle config: pipeline.global_window " +
                                std::to_string(p.global_window) + " != global.seq_len " +
                                std::to_string(c.global.seq_len));
  }
  if (p.local_window != c.local.seq_len) {
    return InvalidArgumentError("bundle config: pipeline.local_window " +
                                std::to_string(p.local_window) + " != local.seq_len " +
                                std::to_string(c.local.seq_len));
  }
  if (c.global.nfeats != c.local.nfeats) {
    return InvalidArgumentError("bundle config: global.nfeats != local.nfeats");
  }
  return OkStatus();
}

std::string ConfigToJson(const BundleConfig& c) {
  const json j = {{"global", NetworkToJson(c.global, false)},
                  {"local", NetworkToJson(c.local, true)},
                  {"pipeline",
                   {{"global_window", c.pipeline.global_window},
                    {"local_window", c.pipeline.local_window},
                    {"primitive_len", c.pipeline.primitive_len},
                    {"global_sample_len", c.pipeline.global_sample_len},
                    {"fps", c.pipeline.fps}}}};
  return j.dump();
}

StatusOr<BundleConfig> ConfigFromJson(const std::string& json_text) {
  const json j = json::parse(json_text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) {
    return InvalidArgumentError("bundle config: not a JSON object");
  }
  BundleConfig c;
  for (const char* key : {"global", "local", "pipeline"}) {
    if (!j.contains(key)) return InvalidArgumentError(std::string("bundle config: missing ") + key);
  }
  LODGE_RETURN_IF_ERROR(NetworkFromJson(j["global"], "global", false, &c.global));
  LODGE_RETURN_IF_ERROR(NetworkFromJson(j["local"], "local", true, &c.local));
  const json& p = j["pipeline"];
  if (!p.is_object()) return InvalidArgumentError("bundle config: pipeline is not an object");
  LODGE_RETURN_IF_ERROR(ReadInt(p, "pipeline", "global_window", true, &c.pipeline.global_window));
  LODGE_RETURN_IF_ERROR(ReadInt(p, "pipeline", "local_window", true, &c.pipeline.local_window));
  LODGE_RETURN_IF_ERROR(ReadInt(p, "pipeline", "primitive_len", true, &c.pipeline.primitive_len));
  LODGE_RETURN_IF_ERROR(
      ReadInt(p, "pipeline", "global_sample_len", true, &c.pipeline.global_sample_len));
  LODGE_RETURN_IF_ERROR(ReadInt(p, "pipeline", "fps", true, &c.pipeline.fps));
  LODGE_RETURN_IF_ERROR(ValidateConfig(c));
  return c;
}

}  // namespace lodge::bundle
