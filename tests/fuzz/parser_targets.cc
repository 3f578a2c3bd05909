// The parser fuzz targets (fuzz_targets.h): checkpoint pickles and torch zips, safetensors
// bundles, .npy, BVH, keyframe JSON and audio files.
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <string>
#include <unordered_set>
#include <vector>

#include "common/audio/audio_file.h"
#include "common/base/file_util.h"
#include "common/base/npy.h"
#include "common/bundle/bundle.h"
#include "common/bundle/safetensors.h"
#include "common/convert/pickle.h"
#include "common/convert/torch_file.h"
#include "common/pipeline/keyframes.h"
#include "tests/fuzz/fuzz_targets.h"
#include "tests/motion/bvh_reader.h"

namespace lodge::fuzz {
namespace {

// An invariant of the code under test broke (not a rejected input): report like a crash, so
// libFuzzer saves the input.
[[noreturn]] void InvariantFailed(const char* target, const std::string& what) {
  std::fprintf(stderr, "fuzz target %s: invariant violated: %s\n", target, what.c_str());
  std::abort();
}

// The 30 fps of the official pipeline (spec §3: 30 fps motion), used to turn "time" into frames.
constexpr int kFuzzFps = 30;

}  // namespace

std::string ScratchDir() {
  static const std::string dir = [] {
    std::string templ = (std::filesystem::temp_directory_path() / "lodge-fuzz-XXXXXX").string();
    if (mkdtemp(templ.data()) == nullptr) InvariantFailed("scratch", "mkdtemp failed");
    return templ;
  }();
  struct Remover {
    ~Remover() {
      std::error_code ec;
      std::filesystem::remove_all(dir, ec);
    }
  };
  static Remover remover;
  return dir;
}

std::string WriteScratchFile(const std::string& name, const uint8_t* data, size_t size) {
  const std::string path = ScratchDir() + "/" + name;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) InvariantFailed("scratch", "cannot create " + path);
  if (size > 0 && std::fwrite(data, 1, size, f) != size) InvariantFailed("scratch", "short write");
  std::fclose(f);
  return path;
}

Status FuzzPickle(const uint8_t* data, size_t size) {
  auto root = bundle::pickle::Unpickle(data, size, "fuzz.pkl");
  if (!root.ok()) return root.status();
  (void)(*root)->Describe();
  return OkStatus();
}

Status FuzzTorchFile(const uint8_t* data, size_t size) {
  const std::string path = WriteScratchFile("fuzz.pt", data, size);
  auto file = bundle::TorchFile::Open(path);
  if (!file.ok()) return file.status();
  // Read every FloatStorage tensor reachable from the root, the way the converter does. The
  // memo can share values, so the walk visits each node once (iteratively: pickles nest deep).
  Status first_error;
  std::vector<const bundle::pickle::Value*> stack = {&(*file)->root()};
  std::unordered_set<const bundle::pickle::Value*> seen;
  int index = 0;
  while (!stack.empty()) {
    const bundle::pickle::Value* v = stack.back();
    stack.pop_back();
    if (v == nullptr || !seen.insert(v).second) continue;
    if (v->kind == bundle::pickle::Kind::kTensor && v->tensor.storage &&
        v->tensor.storage->type == "FloatStorage") {
      auto values = (*file)->ReadFloat32(v->tensor, "tensor #" + std::to_string(index++));
      if (!values.ok() && first_error.ok()) first_error = values.status();
    }
    for (const auto& item : v->items) stack.push_back(item.get());
    for (const auto& [key, value] : v->entries) {
      stack.push_back(key.get());
      stack.push_back(value.get());
    }
    stack.push_back(v->state.get());
  }
  return first_error;
}

Status FuzzSafetensors(const uint8_t* data, size_t size) {
  auto header = bundle::ParseSafetensorsHeader(data, size, "fuzz.safetensors");
  if (header.ok()) {
    for (const auto& t : header->tensors) {
      if (t.begin > t.end || t.end > size || t.begin < header->data_start) {
        InvariantFailed("safetensors", "entry " + t.name + " outside the buffer");
      }
    }
  }
  // The product loader too (mmap, header, config and tensor-name validation). A bundle needs
  // every tensor of its config (megabytes), so seeds rarely get through it: the result is the
  // header parser's.
  const std::string path = WriteScratchFile("fuzz.safetensors", data, size);
  (void)bundle::Bundle::Open(path);
  return header.status();
}

Status FuzzNpy(const uint8_t* data, size_t size) {
  auto array = ParseNpy(data, size, "fuzz.npy");
  if (!array.ok()) return array.status();
  // Round trip: what we write must parse back to the same array.
  const std::vector<uint8_t> bytes = SerializeNpy(*array);
  auto again = ParseNpy(bytes.data(), bytes.size(), "fuzz.npy (rewritten)");
  if (!again.ok())
    InvariantFailed("npy", "rewritten array does not parse: " + again.status().ToString());
  if (again->shape != array->shape || again->dtype != array->dtype ||
      again->bytes != array->bytes) {
    InvariantFailed("npy", "round trip changed the array");
  }
  return OkStatus();
}

Status FuzzBvh(const uint8_t* data, size_t size) {
  testing::BvhFile bvh;
  std::string error;
  if (!testing::ParseBvh(std::string(reinterpret_cast<const char*>(data), size), &bvh, &error)) {
    return InvalidArgumentError("fuzz.bvh: " + error);
  }
  const std::vector<double> positions = testing::BvhJointPositions(bvh);
  if (positions.size() != static_cast<size_t>(bvh.frames) * bvh.joints.size() * 3) {
    InvariantFailed("bvh", "positions size does not match frames x joints x 3");
  }
  return OkStatus();
}

Status FuzzKeyframes(const uint8_t* data, size_t size) {
  // Keyframes may name rows of a motion .npy next to the JSON ("pose": "m.npy:2"): give them one.
  static const std::string base_dir = [] {
    const std::string dir = ScratchDir() + "/keyframes";
    if (!MakeDirectories(dir).ok()) InvariantFailed("keyframes", "cannot create " + dir);
    std::vector<float> motion(4 * 139, 0.5f);
    const std::vector<uint8_t> npy = SerializeNpy(MakeNpyFloat32({4, 139}, motion.data()));
    WriteScratchFile("keyframes/m.npy", npy.data(), npy.size());
    return dir;
  }();
  auto keyframes = pipeline::ParseKeyframes(std::string(reinterpret_cast<const char*>(data), size),
                                            base_dir, "fuzz.json", kFuzzFps);
  if (!keyframes.ok()) return keyframes.status();
  for (const auto& k : *keyframes) {
    if (k.pose.size() != 139)
      InvariantFailed("keyframes", "pose of " + std::to_string(k.pose.size()));
  }
  return OkStatus();
}

Status FuzzAudio(const uint8_t* data, size_t size) {
  const std::string path = WriteScratchFile("fuzz.audio", data, size);
  audio::DecodeOptions options;
  options.num_threads = 2;  // also the parallel-seek path
  auto buffer = audio::DecodeFile(path, options);
  auto mono = audio::DecodeMono(path, options);
  if (buffer.ok() != mono.ok() && buffer.ok()) {
    // DecodeMono also rejects non-finite samples; anything else must agree.
    if (mono.status().code() != StatusCode::kInvalidArgument) {
      InvariantFailed("audio", "DecodeFile ok but DecodeMono " + mono.status().ToString());
    }
  }
  if (buffer.ok() && mono.ok() && static_cast<int64_t>(mono->samples.size()) != buffer->frames()) {
    InvariantFailed("audio", "DecodeMono and DecodeFile disagree on the length");
  }
  if (!buffer.ok()) return buffer.status();
  return mono.status();
}

}  // namespace lodge::fuzz
