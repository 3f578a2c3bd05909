lodge_test(NAME random_test SOURCES noise_test.cc LIBS lodge::random)
lodge_test(NAME diffusion_unit_test SOURCES sampler_unit_test.cc LIBS lodge::diffusion)
# Golden sampler runs with the tiny networks (converted from tests/data/golden/tiny_*).
lodge_test(NAME sampler_golden_test SOURCES sampler_golden_test.cc
           LIBS lodge::pipeline lodge_pipeline_testing LABELS golden)
# 4000 tiny-network passes: minutes on this machine, so not in the default run.
lodge_test(NAME sampler_ddpm_golden_test SOURCES sampler_ddpm_golden_test.cc
           LIBS lodge::pipeline lodge_pipeline_testing LABELS golden heavy TIMEOUT 1800)
