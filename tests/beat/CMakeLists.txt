# Tempo and beat tracking against librosa 0.7.2 golden envelopes and summaries.
lodge_test(NAME beat_test
  SOURCES beat_test.cc
  LIBS lodge::beat nlohmann_json::nlohmann_json
  LABELS golden)
