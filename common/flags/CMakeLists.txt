lodge_library(NAME flags
  SOURCES flags.cc
  PUBLIC_DEPS lodge::base CLI11::CLI11)
