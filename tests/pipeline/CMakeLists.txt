lodge_test(NAME pipeline_unit_test SOURCES pipeline_unit_test.cc LIBS lodge::pipeline LABELS unit golden)
