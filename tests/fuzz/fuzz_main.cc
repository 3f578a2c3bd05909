// libFuzzer entry point for one target of fuzz_targets.h, chosen at compile time
// (-DLODGE_FUZZ_TARGET=FuzzPickle, ...; tests/fuzz/CMakeLists.txt builds one executable each).
#include <google/protobuf/stubs/logging.h>

#include <cstddef>
#include <cstdint>

#include "common/base/logging.h"
#include "tests/fuzz/fuzz_targets.h"
#include "tests/fuzz/lsan_suppressions.h"

#ifndef LODGE_FUZZ_TARGET
#error "define LODGE_FUZZ_TARGET to a function of tests/fuzz/fuzz_targets.h"
#endif

extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) {
  // Every rejected input is logged by the code under test; at fuzzing speed that is noise.
  lodge::InitLogging(lodge::LogLevel::kOff);
  google::protobuf::SetLogHandler(nullptr);  // "invalid UTF-8" on every mutated string field
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  (void)lodge::fuzz::LODGE_FUZZ_TARGET(data, size);
  return 0;
}
