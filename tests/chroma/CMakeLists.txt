# chroma_cens, CQT and tuning against librosa 0.7.2 golden data.
lodge_test(NAME chroma_test
  SOURCES chroma_test.cc
  LIBS lodge::chroma lodge::audio nlohmann_json::nlohmann_json
  LABELS golden)
