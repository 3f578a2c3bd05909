lodge_test(NAME features_test
  SOURCES music_features_test.cc
  LIBS lodge::features lodge::audio
  LABELS unit)
lodge_test(NAME features_golden_test
  SOURCES features_golden_test.cc music_features_golden_test.cc
  LIBS lodge::features lodge::audio nlohmann_json::nlohmann_json
  LABELS golden)
lodge_test(NAME features_heavy_test
  SOURCES music_features_long_test.cc
  LIBS lodge::features lodge::audio
  LABELS heavy
  TIMEOUT 1200)
