# Benchmarks (LODGE_BUILD_BENCHMARKS).
find_package(benchmark REQUIRED)
add_executable(bundle_bench bundle_bench.cc)
target_link_libraries(bundle_bench PRIVATE lodge::bundle benchmark::benchmark lodge_warnings lodge_options)
target_compile_definitions(bundle_bench PRIVATE LODGE_TEST_DATA_DIR="${LODGE_TEST_DATA_DIR}")
