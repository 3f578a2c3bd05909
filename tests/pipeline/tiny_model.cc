#include "tests/pipeline/tiny_model.h"

#include <unistd.h>

#include <filesystem>
#include <mutex>

#include "common/convert/convert.h"
#include "tests/util/test_util.h"

namespace lodge::pipeline_testing {

StatusOr<std::string> TinyBundlePath() {
  static std::mutex mu;
  std::lock_guard<std::mutex> lock(mu);
  const auto dir =
      std::filesystem::temp_directory_path() / ("lodge_tiny_bundle_" + std::to_string(::getpid()));
  const std::string path = (dir / "tiny.safetensors").string();
  if (std::filesystem::exists(path)) return path;
  std::filesystem::create_directories(dir);
  bundle::ConvertOptions options;
  options.global_checkpoint = lodge::testing::TestDataPath("golden/tiny_global/epoch=2999.ckpt");
  options.local_checkpoint = lodge::testing::TestDataPath("golden/tiny_local/epoch=299.ckpt");
  options.normalizer = lodge::testing::TestDataPath("golden/normalizer/Normalizer.pth");
  LODGE_ASSIGN_OR_RETURN(const bundle::ConvertReport report,
                         bundle::ConvertCheckpoints(options, path));
  (void)report;
  return path;
}

StatusOr<std::shared_ptr<const pipeline::LodgeModel>> TinyModel(nn::ops::Precision precision) {
  LODGE_ASSIGN_OR_RETURN(const std::string path, TinyBundlePath());
  return pipeline::LodgeModel::Load(path, precision);
}

std::vector<float> MusicRows(int64_t begin, int64_t end) {
  const NpyArray f = lodge::testing::LoadNpy("golden/music_F_corder.npy");
  const std::vector<float> all = f.ToFloat();
  const int64_t d = f.shape.size() == 2 ? f.shape[1] : 0;
  return std::vector<float>(all.begin() + begin * d, all.begin() + end * d);
}

}  // namespace lodge::pipeline_testing
