lodge_test(NAME eval_golden_test
  SOURCES metrics_golden_test.cc
  LIBS lodge::eval nlohmann_json::nlohmann_json
  LABELS golden)
# Runs the `lodge` binary on fixtures written from the golden joints (per-file values checked
# against the golden features and BAS).
lodge_test(NAME eval_cli_test
  SOURCES eval_cli_test.cc
  LIBS lodge::base nlohmann_json::nlohmann_json
  LABELS golden)
target_compile_definitions(eval_cli_test PRIVATE LODGE_CLI_PATH="$<TARGET_FILE:lodge>")
add_dependencies(eval_cli_test lodge)
lodge_test(NAME eval_unit_test
  SOURCES eval_unit_test.cc
  LIBS lodge::eval lodge::motion
  LABELS unit)
