# Tests of lodge_nn: golden forward passes (label golden), unit tests on random tiny bundles,
# and the full-size preset (label heavy: writes and maps a 430 MB random bundle).
add_library(lodge_nn_testing STATIC memory_bundle.cc tiny_bundle.cc)
target_include_directories(lodge_nn_testing PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lodge_nn_testing PUBLIC lodge::nn lodge::bundle lodge::convert lodge::base lodge_test_util
                      PRIVATE lodge_warnings lodge_options)

lodge_test(NAME nn_golden_test SOURCES nn_golden_test.cc LIBS lodge::nn lodge_nn_testing
           LABELS golden)
lodge_test(NAME nn_unit_test SOURCES nn_unit_test.cc nn_ops_test.cc intra_op_pool_test.cc
           malloc_counter.cc
           LIBS lodge::nn lodge_nn_testing)
lodge_test(NAME nn_full_size_test SOURCES nn_full_size_test.cc malloc_counter.cc
           LIBS lodge::nn lodge::bundle lodge::convert LABELS heavy)
