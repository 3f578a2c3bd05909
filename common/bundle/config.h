// The bundle's model configuration: BundleConfig <-> the `config` metadata JSON (format:
// docs/architecture.md, "The bundle"), the presets `lodge convert --random` knows, and the
// consistency checks every loader applies before trusting the dims.
//
// Presets: kFull = the released LODGE networks (spec §2.2-2.3: D 512, FF 1024, 8 heads, global 8
// decoder layers / seq_len 1024, local 9 decoder layers / seq_len 256, 16 genres);
// kTiny = the golden tiny models (../shared/golden/README.md "Tiny models": D 64, FF 128,
// 4 heads, everything else as released).
//
// Thread-safety: pure functions.
#ifndef LODGE_COMMON_BUNDLE_CONFIG_H_
#define LODGE_COMMON_BUNDLE_CONFIG_H_

#include <string>

#include "common/base/status.h"
#include "common/bundle/bundle.h"

namespace lodge::bundle {

enum class Preset { kTiny, kFull };

// "tiny" | "full" -> Preset; InvalidArgument naming the text otherwise.
StatusOr<Preset> ParsePreset(const std::string& text);
BundleConfig PresetConfig(Preset preset);

// Checks that every dim is positive, latent_dim is a multiple of num_heads and even (rotary
// pairs), the local network has genres/style/refine dims and the global one has none, and the
// pipeline layout is consistent (global_sample_len a multiple of primitive_len, windows match
// the networks' seq_len). The message names the offending field.
Status ValidateConfig(const BundleConfig& config);

// Serialises to the `config` JSON text (keys as in docs/architecture.md).
std::string ConfigToJson(const BundleConfig& config);
// Parses and validates the `config` JSON text; errors name the missing or ill-typed field.
StatusOr<BundleConfig> ConfigFromJson(const std::string& json_text);

}  // namespace lodge::bundle

#endif  // LODGE_COMMON_BUNDLE_CONFIG_H_
