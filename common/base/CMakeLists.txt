lodge_library(NAME base
  SOURCES status.cc npy.cc file_util.cc sha256.cc mapped_file.cc logging.cc simd.cc parallel_for.cc huge_pages.cc
    duration.cc utf8.cc
  PUBLIC_DEPS Eigen3::Eigen spdlog::spdlog fmt::fmt
  PRIVATE_DEPS OpenSSL::Crypto Threads::Threads)
