// Fuzz targets (issue #11, "Fuzzers"): one function per hostile-input parser or message
// handler, shared by the libFuzzer executables (fuzz_main.cc, built with -DLODGE_BUILD_FUZZERS=ON
// and clang) and the default build's regression test (regression_test.cc), which replays the
// seed corpus (corpus/<target>/) and every input that once crashed (regressions/<target>/).
//
// Contract of a target: it never crashes, leaks or trips a sanitizer on any input, and it
// returns the Status the code under test gave for the input (OK for a valid input). The
// regression test asserts a clean error Status for every committed crasher.
//
// Targets that need files (libzip, libsndfile, mmap loaders) write the input to a private
// scratch file first; the cluster targets run a real Coordinator / Worker in this process and
// feed the input as frames over inproc:// sockets (FuzzCluster below), so they exercise the
// production receive -> validate -> parse -> dispatch path without any test-only seam.
#ifndef LODGE_TESTS_FUZZ_FUZZ_TARGETS_H_
#define LODGE_TESTS_FUZZ_FUZZ_TARGETS_H_

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "common/base/status.h"

namespace lodge::fuzz {

using TargetFn = Status (*)(const uint8_t* data, size_t size);

struct Target {
  const char* name;  // also the corpus/<name> and regressions/<name> folder
  TargetFn fn;
};

// Parsers (parser_targets.cc).
Status FuzzPickle(const uint8_t* data, size_t size);       // bundle::pickle::Unpickle
Status FuzzTorchFile(const uint8_t* data, size_t size);    // TorchFile::Open + every tensor read
Status FuzzSafetensors(const uint8_t* data, size_t size);  // header parser + Bundle::Open
Status FuzzNpy(const uint8_t* data, size_t size);          // ParseNpy
Status FuzzBvh(const uint8_t* data, size_t size);          // tests/motion BVH reader + FK
Status FuzzKeyframes(const uint8_t* data, size_t size);    // pipeline::ParseKeyframes
Status FuzzAudio(const uint8_t* data, size_t size);        // audio::DecodeFile / DecodeMono
// Message handlers (cluster_targets.cc).
Status FuzzCoordinator(const uint8_t* data, size_t size);  // worker + client frames
Status FuzzWorker(const uint8_t* data, size_t size);       // coordinator frames to a worker
Status FuzzSegmentTask(const uint8_t* data, size_t size);  // SegmentTask -> SegmentJob

const std::vector<Target>& AllTargets();

// A per-process scratch directory (created on first use, removed at exit) and a file in it
// holding `data`; `name` keeps the extension the decoder may look at.
std::string ScratchDir();
std::string WriteScratchFile(const std::string& name, const uint8_t* data, size_t size);

}  // namespace lodge::fuzz

#endif  // LODGE_TESTS_FUZZ_FUZZ_TARGETS_H_
