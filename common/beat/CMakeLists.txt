# lodge_beat: librosa 0.7.2 tempo estimate and the "old" dynamic-programming beat tracker.
lodge_library(NAME beat
  SOURCES tempo.cc beat_track.cc
  PUBLIC_DEPS lodge::base Eigen3::Eigen)
