# lodge_chroma: librosa 0.7.2 tuning estimate, multirate CQT and chroma_cens.
lodge_library(NAME chroma
  SOURCES tuning.cc cqt.cc chroma_cens.cc
  PUBLIC_DEPS lodge::base lodge::audio Eigen3::Eigen)
# Filter construction follows numpy operation by operation: no FMA contraction.
target_compile_options(lodge_chroma PRIVATE -ffp-contract=off)
