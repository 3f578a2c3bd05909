// Test support: the golden tiny models (tests/data/golden/tiny_global, tiny_local and the
// synthetic normalizer) converted by `lodge convert`'s library into a scratch bundle and loaded
// as a LodgeModel. Converted once per test process.
#ifndef LODGE_TESTS_PIPELINE_TINY_MODEL_H_
#define LODGE_TESTS_PIPELINE_TINY_MODEL_H_

#include <memory>
#include <string>
#include <vector>

#include "common/base/status.h"
#include "common/pipeline/model.h"

namespace lodge::pipeline_testing {

// The converted bundle's path (created on first call).
StatusOr<std::string> TinyBundlePath();
StatusOr<std::shared_ptr<const pipeline::LodgeModel>> TinyModel(
    nn::ops::Precision precision = nn::ops::Precision::kFp32);

// Rows [begin, end) of tests/data/golden/music_F.npy as float32 (the official code casts).
std::vector<float> MusicRows(int64_t begin, int64_t end);

}  // namespace lodge::pipeline_testing

#endif  // LODGE_TESTS_PIPELINE_TINY_MODEL_H_
