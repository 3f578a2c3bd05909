# Benchmarks (LODGE_BUILD_BENCHMARKS).
find_package(benchmark REQUIRED)
add_executable(bundle_bench bundle_bench.cc)
target_link_libraries(bundle_bench PRIVATE lodge::bundle benchmark::benchmark lodge_warnings lodge_options)
target_compile_definitions(bundle_bench PRIVATE LODGE_TEST_DATA_DIR="${LODGE_TEST_DATA_DIR}")
# Benchmarks (LODGE_BUILD_BENCHMARKS). Run by hand; they print ratios measured side by side.
#   nn_forward_bench: one full-size local window step (uncond + cond Forward) vs a plain Eigen
#   GEMM of the same FLOP count (see the file header).
add_executable(nn_forward_bench nn_forward_bench.cc)
target_link_libraries(nn_forward_bench PRIVATE lodge::nn lodge::bundle lodge_warnings
                      lodge_options)
add_executable(motion_bench motion_bench.cc)
target_link_libraries(motion_bench PRIVATE lodge::motion lodge_warnings lodge_options)
