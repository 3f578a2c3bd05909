# lodge_audio: decoding (libsndfile), resampling (resampy 0.3.1 kaiser_best/kaiser_fast), FFT, STFT.
lodge_library(NAME audio
  SOURCES audio_file.cc resample.cc fft.cc stft.cc
  PUBLIC_DEPS lodge::base Eigen3::Eigen
  PRIVATE_DEPS PkgConfig::SNDFILE Threads::Threads)
# The kernels reproduce numpy/numba float64 arithmetic operation by operation: no FMA contraction.
target_compile_options(lodge_audio PRIVATE -ffp-contract=off)
# Complex products without the C99 Annex G inf/NaN recovery call (finite results unchanged; fft.h).
# (GCC only: clang 14 has no such flag; the fuzz build does not check numerics.)
set_source_files_properties(fft.cc PROPERTIES COMPILE_OPTIONS $<$<CXX_COMPILER_ID:GNU>:-fcx-limited-range>)
