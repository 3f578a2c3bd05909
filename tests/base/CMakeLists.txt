lodge_test(NAME base_test SOURCES status_test.cc npy_test.cc file_util_test.cc duration_test.cc
  parallel_for_test.cc scratch_dir_test.cc utf8_test.cc
  LIBS lodge::base)
