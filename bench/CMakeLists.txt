# Benchmarks (LODGE_BUILD_BENCHMARKS). Not tests: run by hand, report ratios measured side by side.

# features_bench: 35-dim music features of a 3-minute 44.1 kHz song (branch features).
add_executable(features_bench features_bench.cc)
target_compile_definitions(features_bench PRIVATE LODGE_TEST_DATA_DIR="${LODGE_TEST_DATA_DIR}")
target_link_libraries(features_bench PRIVATE lodge::features lodge::chroma lodge::beat lodge::audio
                      PkgConfig::SNDFILE lodge_warnings lodge_options)

# resample_bench: plain vs phase-locked resampy kernel (branch features).
add_executable(resample_bench resample_bench.cc)
target_link_libraries(resample_bench PRIVATE lodge::audio lodge_warnings lodge_options)

# cluster_overhead_bench: coordinator cost per segment vs the segment's compute (branch cluster).
add_executable(cluster_overhead_bench cluster_overhead_bench.cc)
target_link_libraries(cluster_overhead_bench PRIVATE lodge::coordinator lodge::bundle lodge_warnings lodge_options)
