# lodge_diffusion: schedule, constraints, DDIM/DDPM samplers, and the Denoiser adapters over
# lodge::nn. Never links ZeroMQ or protobuf.
lodge_library(NAME diffusion
  SOURCES schedule.cc constraint.cc sampler_options.cc sampler.cc lodge_denoisers.cc
  PUBLIC_DEPS lodge::base lodge::random lodge::nn)
if(TARGET lodge_bundle)
  target_link_libraries(lodge_diffusion PUBLIC lodge::bundle)
endif()
# The samplers follow torch's float32 order of operations: no implicit fused multiply-adds.
target_compile_options(lodge_diffusion PRIVATE -ffp-contract=off)
