# Bundle tests: tensor-name table, safetensors loader/writer, random bundles, checkpoint
# conversion. Golden-data comparisons carry the `golden` label.
add_library(lodge_bundle_test_util STATIC bundle_test_util.cc)
target_link_libraries(lodge_bundle_test_util
  PUBLIC lodge::base lodge_test_util nlohmann_json::nlohmann_json GTest::gtest
  PRIVATE lodge_warnings lodge_options)
target_include_directories(lodge_bundle_test_util PUBLIC ${PROJECT_SOURCE_DIR})

lodge_test(NAME bundle_test
  SOURCES bundle_test.cc
  LIBS lodge::bundle lodge_bundle_test_util
  LABELS unit)
lodge_test(NAME bundle_golden_test
  SOURCES tensor_names_test.cc
  LIBS lodge::bundle lodge_bundle_test_util
  LABELS golden)
