// Helpers shared by the bundle tests: golden tensor tables and header surgery on safetensors
// files.
#ifndef LODGE_TESTS_BUNDLE_BUNDLE_TEST_UTIL_H_
#define LODGE_TESTS_BUNDLE_BUNDLE_TEST_UTIL_H_

#include <cstdint>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

namespace lodge::bundle::testing {

struct GoldenTensor {
  std::string key;
  std::vector<int64_t> shape;
  std::string dtype;
  std::string sha256;  // of the raw little-endian bytes (empty in keys_*.json)
  double sum = 0;
};

// tests/data/golden/<relative> parsed as JSON (fails the test on error).
nlohmann::json LoadJson(const std::string& relative);
// tiny_*/tensors.json entries.
std::vector<GoldenTensor> LoadTensorsJson(const std::string& relative);
// keys_*.json "keys" entries (relative to the network).
std::vector<GoldenTensor> LoadKeysJson(const std::string& relative);

// Copies the safetensors file `src` to `dst` after `edit` changed its header JSON. The data
// buffer is copied unchanged (offsets in the edited header refer to it). `truncate_data` drops
// that many bytes from the end.
void RewriteSafetensors(const std::string& src, const std::string& dst,
                        const std::function<void(nlohmann::json&)>& edit, size_t truncate_data = 0);

// Writes a safetensors file whose header lists `tensors` (F32, laid out contiguously in this
// order) with `metadata`, and whose data buffer is a sparse hole of the right size (zeros, no
// disk I/O): lets tests feed full-size key lists to the loader cheaply.
void WriteSparseSafetensors(
    const std::string& path,
    const std::vector<std::pair<std::string, std::vector<int64_t>>>& tensors,
    const std::map<std::string, std::string>& metadata);

}  // namespace lodge::bundle::testing

#endif  // LODGE_TESTS_BUNDLE_BUNDLE_TEST_UTIL_H_
