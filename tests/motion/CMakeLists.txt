lodge_test(NAME motion_test
  SOURCES rotation_test.cc fk_test.cc bvh_test.cc bvh_reader.cc
  LIBS lodge::motion
  LABELS unit golden)
