# lodge::bundle provides the Bundle interface the schedule is read from (header-only use here).
lodge_library(NAME diffusion
  SOURCES schedule.cc constraint.cc sampler_options.cc sampler.cc
  PUBLIC_DEPS lodge::base lodge::random)
if(TARGET lodge_bundle)
  target_link_libraries(lodge_diffusion PUBLIC lodge::bundle)
endif()
