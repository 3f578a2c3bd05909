lodge_test(NAME random_test SOURCES noise_test.cc LIBS lodge::random)
lodge_test(NAME diffusion_unit_test SOURCES sampler_unit_test.cc LIBS lodge::diffusion)
