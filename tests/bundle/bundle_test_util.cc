#include "tests/bundle/bundle_test_util.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>

#include "common/base/file_util.h"
#include "tests/util/test_util.h"

namespace lodge::bundle::testing {

nlohmann::json LoadJson(const std::string& relative) {
  auto text = ReadFileString(lodge::testing::TestDataPath(relative));
  if (!text.ok()) {
    ADD_FAILURE() << text.status().ToString();
    return nlohmann::json();
  }
  return nlohmann::json::parse(*text);
}

std::vector<GoldenTensor> LoadTensorsJson(const std::string& relative) {
  std::vector<GoldenTensor> out;
  const nlohmann::json j = LoadJson(relative);
  for (const auto& e : j) {
    out.push_back(GoldenTensor{e["key"], e["shape"].get<std::vector<int64_t>>(), e["dtype"],
                               e["sha256"], e["sum_f64"].get<double>()});
  }
  return out;
}

std::vector<GoldenTensor> LoadKeysJson(const std::string& relative) {
  std::vector<GoldenTensor> out;
  const nlohmann::json j = LoadJson(relative);
  for (const auto& e : j["keys"]) {
    out.push_back(GoldenTensor{e[0], e[1].get<std::vector<int64_t>>(), e[2], "", 0});
  }
  return out;
}

void RewriteSafetensors(const std::string& src, const std::string& dst,
                        const std::function<void(nlohmann::json&)>& edit, size_t truncate_data) {
  auto bytes = ReadFileBytes(src);
  ASSERT_TRUE(bytes.ok()) << bytes.status().ToString();
  uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | (*bytes)[i];
  nlohmann::json header = nlohmann::json::parse(bytes->begin() + 8, bytes->begin() + 8 + n);
  edit(header);
  std::string text = header.dump();
  // Keep the data 4-byte aligned: pad the header with spaces (allowed by the format).
  text.append((8 - text.size() % 8) % 8, ' ');
  std::vector<uint8_t> out(8);
  for (int i = 0; i < 8; ++i) out[i] = static_cast<uint8_t>(text.size() >> (8 * i));
  out.insert(out.end(), text.begin(), text.end());
  out.insert(out.end(), bytes->begin() + 8 + static_cast<long>(n),
             bytes->end() - static_cast<long>(truncate_data));
  ASSERT_TRUE(WriteFileAtomically(dst, out.data(), out.size()).ok());
}

void WriteSparseSafetensors(
    const std::string& path,
    const std::vector<std::pair<std::string, std::vector<int64_t>>>& tensors,
    const std::map<std::string, std::string>& metadata) {
  nlohmann::json header = nlohmann::json::object();
  uint64_t offset = 0;
  for (const auto& [name, shape] : tensors) {
    uint64_t bytes = 4;
    for (int64_t d : shape) bytes *= static_cast<uint64_t>(d);
    header[name] = {{"dtype", "F32"}, {"shape", shape}, {"data_offsets", {offset, offset + bytes}}};
    offset += bytes;
  }
  header["__metadata__"] = metadata;
  std::string text = header.dump();
  text.append((8 - text.size() % 8) % 8, ' ');
  std::string out(8, '\0');
  for (int i = 0; i < 8; ++i) out[i] = static_cast<char>(text.size() >> (8 * i));
  out += text;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  ASSERT_NE(f, nullptr) << path;
  ASSERT_EQ(std::fwrite(out.data(), 1, out.size(), f), out.size());
  ASSERT_EQ(std::fflush(f), 0);
  ASSERT_EQ(::ftruncate(::fileno(f), static_cast<off_t>(out.size() + offset)), 0);
  std::fclose(f);
}

}  // namespace lodge::bundle::testing
