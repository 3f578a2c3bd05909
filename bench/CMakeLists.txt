# Benchmarks (LODGE_BUILD_BENCHMARKS).
add_executable(motion_bench motion_bench.cc)
target_link_libraries(motion_bench PRIVATE lodge::motion lodge_warnings lodge_options)
