# Benchmarks (LODGE_BUILD_BENCHMARKS). Plain executables printing timings; never tests.
# Report ratios measured side by side on the same machine.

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
