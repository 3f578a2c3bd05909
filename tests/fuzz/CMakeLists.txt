# Fuzzing (issue #11): the targets of fuzz_targets.h as a library; in the default build a unit
# test replays the seed corpus and the committed crashers (regressions/); with
# -DLODGE_BUILD_FUZZERS=ON (clang: CC=clang CXX=clang++, a separate build dir; .ci/sanitize's
# build-asan, whose ASan+UBSan tests share it) one libFuzzer executable per target and a short
# run of each under the CTest label `fuzz`.
# fake_pipeline.cc's ComputeResult (for the scheduler tests) uses GoogleTest's EXPECT_*, so the
# fuzzers link gtest too (without gtest_main; nothing of it runs in a fuzz target).
find_package(GTest REQUIRED)
lodge_library(NAME fuzz_targets
  SOURCES parser_targets.cc cluster_targets.cc
          ../motion/bvh_reader.cc     # the BVH reader under test (tests/motion)
          ../cluster/fake_pipeline.cc  # the coordinator's backend and the worker's seam
  PUBLIC_DEPS lodge::coordinator lodge::worker lodge::bundle lodge::convert lodge::audio lodge::pipeline
              GTest::gtest)

set(_fuzz_dir "${CMAKE_CURRENT_SOURCE_DIR}")

if(LODGE_BUILD_TESTS)
  lodge_test(NAME fuzz_regression_test
    SOURCES regression_test.cc
    LIBS lodge_fuzz_targets
    LABELS unit)
  target_compile_definitions(fuzz_regression_test PRIVATE LODGE_FUZZ_DIR="${_fuzz_dir}")

  # Writes corpus/ (run by hand; see gen_corpus.cc).
  add_executable(lodge_fuzz_gen_corpus gen_corpus.cc ../bundle/torch_test_writer.cc)
  target_link_libraries(lodge_fuzz_gen_corpus PRIVATE lodge_fuzz_targets lodge_test_util
                        PkgConfig::SNDFILE PkgConfig::LIBZIP GTest::gtest lodge_warnings
                        lodge_options)
endif()

if(LODGE_BUILD_FUZZERS)
  set(LODGE_FUZZ_SECONDS 30 CACHE STRING "lodge: seconds per fuzzer in the `fuzz` CTest label")
  # A fixed seed makes a CI run's inputs the same as a run by hand with the same seed (a finding
  # reproduces with the command ctest prints); 0 lets libFuzzer pick one (long runs by hand).
  set(LODGE_FUZZ_SEED 1 CACHE STRING "lodge: libFuzzer -seed of the `fuzz` label (0: random)")
  # name -> entry function (fuzz_targets.h).
  set(_fuzz_targets
    pickle=FuzzPickle torch_file=FuzzTorchFile safetensors=FuzzSafetensors npy=FuzzNpy
    bvh=FuzzBvh keyframes=FuzzKeyframes audio=FuzzAudio coordinator=FuzzCoordinator
    worker=FuzzWorker segment_task=FuzzSegmentTask)
  add_custom_target(fuzzers)
  foreach(pair IN LISTS _fuzz_targets)
    string(REPLACE "=" ";" pair "${pair}")
    list(GET pair 0 name)
    list(GET pair 1 fn)
    add_executable(fuzz_${name} fuzz_main.cc)
    target_compile_definitions(fuzz_${name} PRIVATE LODGE_FUZZ_TARGET=${fn})
    target_link_libraries(fuzz_${name} PRIVATE lodge_fuzz_targets lodge_warnings lodge_options)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    add_dependencies(fuzzers fuzz_${name})
    # New inputs go to the build tree; the committed seeds are read only.
    set(_work "${CMAKE_BINARY_DIR}/fuzz-corpus/${name}")
    set(_artifacts "${CMAKE_BINARY_DIR}/fuzz-artifacts")
    file(MAKE_DIRECTORY "${_work}" "${_artifacts}")
    # 2 GiB RSS (libFuzzer's default) and 512 MiB per allocation: a small input that makes a
    # parser allocate more than that is a finding (size-limit before allocating).
    add_test(NAME fuzz.${name}
      COMMAND fuzz_${name} -seed=${LODGE_FUZZ_SEED} -max_total_time=${LODGE_FUZZ_SECONDS} -rss_limit_mb=2048
              -malloc_limit_mb=512 -timeout=20 -print_final_stats=1
              -artifact_prefix=${_artifacts}/${name}- "${_work}" "${_fuzz_dir}/corpus/${name}")
    set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz
      TIMEOUT 600 ENVIRONMENT "ASAN_OPTIONS=detect_leaks=1")
  endforeach()
endif()
