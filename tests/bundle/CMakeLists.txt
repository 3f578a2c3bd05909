# Bundle tests: tensor-name table, safetensors loader/writer, random bundles, the unpickler and
# torch archive reader, checkpoint conversion, and `lodge convert` through the binary.
# Golden-data comparisons carry the `golden` label.
add_library(lodge_bundle_test_util STATIC bundle_test_util.cc torch_test_writer.cc)
target_link_libraries(lodge_bundle_test_util
  PUBLIC lodge::base lodge_test_util nlohmann_json::nlohmann_json GTest::gtest
  PRIVATE PkgConfig::LIBZIP lodge_warnings lodge_options)
target_include_directories(lodge_bundle_test_util PUBLIC ${PROJECT_SOURCE_DIR})

lodge_test(NAME bundle_test
  SOURCES bundle_test.cc pickle_test.cc
  LIBS lodge::bundle lodge::convert lodge_bundle_test_util
  LABELS unit)
lodge_test(NAME bundle_golden_test
  SOURCES tensor_names_test.cc convert_test.cc torch_file_golden_test.cc
  LIBS lodge::bundle lodge::convert lodge_bundle_test_util
  LABELS golden)
# Runs the `lodge` binary (integration); converting the golden checkpoints is also golden.
lodge_test(NAME bundle_cli_test
  SOURCES cli_test.cc
  LIBS lodge::bundle lodge::convert lodge_bundle_test_util
  LABELS integration
  TEST_LABELS "ConvertCli.ConvertsTheGoldenCheckpoints=golden,integration")
target_compile_definitions(bundle_cli_test PRIVATE LODGE_CLI_PATH="$<TARGET_FILE:lodge>")
add_dependencies(bundle_cli_test lodge)
lodge_test(NAME bundle_full_test
  SOURCES cli_full_test.cc
  LIBS lodge::bundle lodge::convert lodge_bundle_test_util
  LABELS heavy)
target_compile_definitions(bundle_full_test PRIVATE LODGE_CLI_PATH="$<TARGET_FILE:lodge>")
add_dependencies(bundle_full_test lodge)
