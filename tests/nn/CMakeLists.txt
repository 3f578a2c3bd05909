# Tests of lodge_nn: golden forward passes (label golden), unit tests, full-size preset (heavy).
add_library(lodge_nn_testing STATIC memory_bundle.cc tiny_bundle.cc)
target_include_directories(lodge_nn_testing PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lodge_nn_testing PUBLIC lodge::nn lodge::bundle lodge::base lodge_test_util PRIVATE lodge_warnings lodge_options)

lodge_test(NAME nn_golden_test SOURCES nn_golden_test.cc LIBS lodge::nn lodge_nn_testing
           LABELS golden)
lodge_test(NAME nn_unit_test SOURCES nn_unit_test.cc LIBS lodge::nn lodge_nn_testing)
