lodge_test(NAME motion_test
  SOURCES rotation_test.cc fk_test.cc bvh_test.cc bvh_reader.cc export_test.cc
  LIBS lodge::motion nlohmann_json::nlohmann_json
  LABELS unit golden)
