# lodge_features: mel filterbank, power_to_db, MFCC, onset strength, onset peaks, and the 35-dim
# music feature assembly (librosa 0.7.2).
lodge_library(NAME features
  SOURCES mel.cc spectral.cc onset.cc music_features.cc
  PUBLIC_DEPS lodge::base lodge::audio Eigen3::Eigen
  PRIVATE_DEPS lodge::chroma lodge::beat Threads::Threads)
# Reproduces numpy float32/float64 arithmetic operation by operation: no FMA contraction.
target_compile_options(lodge_features PRIVATE -ffp-contract=off)
