# Test support shared with tests/diffusion: the tiny golden models as a LodgeModel.
add_library(lodge_pipeline_testing STATIC tiny_model.cc)
target_include_directories(lodge_pipeline_testing PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lodge_pipeline_testing PUBLIC lodge::pipeline lodge::bundle lodge_test_util
                      PRIVATE lodge_warnings lodge_options)

lodge_test(NAME pipeline_unit_test SOURCES pipeline_unit_test.cc LIBS lodge::pipeline LABELS unit golden)
lodge_test(NAME pipeline_golden_test SOURCES pipeline_golden_test.cc LIBS lodge::pipeline lodge_pipeline_testing
           LABELS golden TIMEOUT 900)
lodge_test(NAME generate_test SOURCES generate_test.cc LIBS lodge::pipeline lodge_pipeline_testing
           LABELS integration TIMEOUT 600)
