lodge_test(NAME audio_test
  SOURCES audio_file_test.cc resample_test.cc stft_test.cc
  LIBS lodge::audio
  LABELS unit)
lodge_test(NAME audio_golden_test
  SOURCES resample_golden_test.cc
  LIBS lodge::audio
  LABELS golden)
