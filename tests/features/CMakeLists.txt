lodge_test(NAME features_golden_test
  SOURCES features_golden_test.cc
  LIBS lodge::features lodge::audio
  LABELS golden)
