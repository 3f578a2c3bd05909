cmake_minimum_required(VERSION 3.25)
project(lodge VERSION 0.1.0 DESCRIPTION "LODGE long-dance generation in C++" LANGUAGES C CXX)

# ---- Options --------------------------------------------------------------------------------
option(LODGE_BUILD_TESTS "lodge: build the GoogleTest suites" ${PROJECT_IS_TOP_LEVEL})
option(LODGE_BUILD_BENCHMARKS "lodge: build the benchmarks" ${PROJECT_IS_TOP_LEVEL})
option(LODGE_WARNINGS_AS_ERRORS "lodge: treat compiler warnings as errors" OFF)
option(LODGE_WERROR "lodge: -Werror (the CI spelling of LODGE_WARNINGS_AS_ERRORS)" OFF)
option(LODGE_ENABLE_ASAN "lodge: build with AddressSanitizer" OFF)
option(LODGE_ENABLE_UBSAN "lodge: build with UndefinedBehaviorSanitizer" OFF)
option(LODGE_ENABLE_TSAN "lodge: build with ThreadSanitizer (not with ASan)" OFF)
option(LODGE_BUILD_FUZZERS "lodge: build the libFuzzer targets (clang; implies ASan+UBSan)" OFF)
# OFF: -march=x86-64-v2, so one binary runs on every node of a cluster (and in Docker images
# built elsewhere); hand-written SIMD kernels pick AVX2 / AVX-512 at run time (common/base/simd.h).
option(LODGE_NATIVE "lodge: tune for the build machine's CPU (-march=native)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
if(NOT DEFINED CMAKE_CXX_STANDARD)
  set(CMAKE_CXX_STANDARD 20)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  set(CMAKE_CXX_EXTENSIONS OFF)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

include(cmake/LodgeOptions.cmake)

# ---- Dependencies (all Debian packages, see deploy/install-deps.sh) -------------------------
find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(spdlog REQUIRED)
find_package(fmt REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(OpenSSL REQUIRED)           # SHA-256 for provenance and model hashes
find_package(SQLite3 REQUIRED)
find_package(Protobuf REQUIRED)
find_package(cppzmq REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SNDFILE REQUIRED IMPORTED_TARGET sndfile>=1.1)
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)
pkg_check_modules(SLEEF REQUIRED IMPORTED_TARGET sleef>=3.4)  # torch's expf/sinf/cosf (nn/ops/sinusoidal.h)

# Paths compiled into tests and tools.
set(LODGE_TEST_DATA_DIR "${PROJECT_SOURCE_DIR}/tests/data")

# ---- Libraries, one per folder; the link graph runs one way ---------------------------------
#   lodge_base ─ lodge_random, lodge_bundle ─ lodge_nn ─ lodge_diffusion ─┬─ lodge_pipeline
#   lodge_base ─ lodge_motion ─────────────────────────────────────────────┘
#   lodge_bundle ─ lodge_convert (`lodge convert`: libzip, libyaml; CLI, tests, benchmarks only)
#   lodge_base ─ lodge_audio ─ lodge_chroma, lodge_beat ─ lodge_features  (songs -> (T, 35))
#   lodge_base + lodge_proto ─ lodge_transport ─┬─ lodge_pipeline_wire ─ lodge_coordinator,
#   lodge_pipeline ─────────────────────────────┘    lodge_worker ─ lodge_local_cluster ─ lodge
# Model, diffusion, audio, motion and pipeline code never link ZeroMQ or protobuf
# (docs/architecture.md has the table).
add_subdirectory(common)
add_subdirectory(proto)
add_subdirectory(coordinator)
add_subdirectory(worker)
add_subdirectory(local_cluster)  # coordinator + workers in one process (inproc://)
add_subdirectory(cli)

if(LODGE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(LODGE_BUILD_FUZZERS AND NOT LODGE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests/fuzz)  # the fuzzers and their `fuzz` CTest label (tests/fuzz)
endif()
if(LODGE_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
