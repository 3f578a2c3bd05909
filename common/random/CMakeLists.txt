lodge_library(NAME random
  SOURCES ctrnorm.cc philox.cc noise.cc
  PUBLIC_DEPS lodge::base)
