# Benchmarks (LODGE_BUILD_BENCHMARKS). Plain executables printing timings; never tests.

# chroma_cens + tempo + beat tracking on a 3-minute signal (the full golden song, tiled).
add_executable(chroma_beat_bench chroma_beat_bench.cc)
target_link_libraries(chroma_beat_bench PRIVATE lodge::chroma lodge::beat lodge::audio
                      lodge_warnings lodge_options)
target_compile_definitions(chroma_beat_bench PRIVATE
  LODGE_TEST_DATA_DIR="${LODGE_TEST_DATA_DIR}")
