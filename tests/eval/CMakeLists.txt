lodge_test(NAME eval_golden_test
  SOURCES metrics_golden_test.cc
  LIBS lodge::eval nlohmann_json::nlohmann_json
  LABELS golden)
