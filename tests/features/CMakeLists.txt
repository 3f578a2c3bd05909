lodge_test(NAME features_golden_test
  SOURCES features_golden_test.cc music_features_golden_test.cc
  LIBS lodge::features lodge::audio nlohmann_json::nlohmann_json
  LABELS golden)
