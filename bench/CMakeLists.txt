# Benchmarks (LODGE_BUILD_BENCHMARKS). Run by hand, never tests; they report ratios measured
# side by side on the same machine.
# bundle_bench alone uses Google Benchmark (libbenchmark-dev, not in deploy/install-deps.sh):
# built only where it is installed.
find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_executable(bundle_bench bundle_bench.cc)
  target_link_libraries(bundle_bench PRIVATE lodge::bundle lodge::convert benchmark::benchmark
                        lodge_warnings lodge_options)
  target_compile_definitions(bundle_bench PRIVATE LODGE_TEST_DATA_DIR="${LODGE_TEST_DATA_DIR}")
else()
  message(STATUS "lodge: libbenchmark-dev not found; bench/bundle_bench is not built")
endif()
#   nn_forward_bench: one full-size local window step (uncond + cond Forward) vs a plain Eigen
#   GEMM of the same FLOP count (see the file header).
add_executable(nn_forward_bench nn_forward_bench.cc)
target_link_libraries(nn_forward_bench PRIVATE lodge::nn lodge::bundle lodge::convert lodge_warnings
                      lodge_options)
add_executable(motion_bench motion_bench.cc)
target_link_libraries(motion_bench PRIVATE lodge::motion_export lodge_warnings lodge_options)

# chroma_cens + tempo + beat tracking on a 3-minute signal (the full golden song, tiled).
add_executable(chroma_beat_bench chroma_beat_bench.cc)
target_link_libraries(chroma_beat_bench PRIVATE lodge::chroma lodge::beat lodge::audio
                      lodge_warnings lodge_options)
target_compile_definitions(chroma_beat_bench PRIVATE
  LODGE_TEST_DATA_DIR="${LODGE_TEST_DATA_DIR}")

# features_bench: 35-dim music features of a 3-minute 44.1 kHz song (branch features).
add_executable(features_bench features_bench.cc)
target_compile_definitions(features_bench PRIVATE LODGE_TEST_DATA_DIR="${LODGE_TEST_DATA_DIR}")
target_link_libraries(features_bench PRIVATE lodge::features lodge::chroma lodge::beat lodge::audio
                      PkgConfig::SNDFILE lodge_warnings lodge_options)

# resample_bench: plain vs phase-locked resampy kernel (branch features).
add_executable(resample_bench resample_bench.cc)
target_link_libraries(resample_bench PRIVATE lodge::audio lodge_warnings lodge_options)

# pipeline_bench: the local stage with 1 vs N threads, and the global stage (branch pipeline).
add_executable(pipeline_bench pipeline_bench.cc)
target_compile_definitions(pipeline_bench PRIVATE LODGE_TEST_DATA_DIR="${LODGE_TEST_DATA_DIR}")
target_link_libraries(pipeline_bench PRIVATE lodge::pipeline lodge::bundle lodge::convert lodge_warnings lodge_options)
# cluster_overhead_bench: coordinator cost per segment vs the segment's compute (branch cluster).
add_executable(cluster_overhead_bench cluster_overhead_bench.cc)
target_link_libraries(cluster_overhead_bench PRIVATE lodge::coordinator lodge::bundle lodge::convert lodge_warnings lodge_options)
# eval_bench: `lodge eval` scoring of 1000 motions x 1024 frames (branch eval).
add_executable(eval_bench eval_bench.cc)
target_link_libraries(eval_bench PRIVATE lodge::eval lodge::motion lodge_warnings lodge_options)
# cluster_sim: one real coordinator (child process) against N simulated workers in one poll
# loop: sustained segments/s, scaling efficiency, coordinator CPU and RSS (issue 16).
add_executable(cluster_sim cluster_sim.cc)
target_link_libraries(cluster_sim PRIVATE lodge::coordinator lodge::convert lodge_warnings lodge_options)
