# lodge_pipeline: song plan, global stage, constraints and keyframes, segment jobs, stitching,
# whole-song generation. Shared by `lodge generate` and the cluster; never links ZeroMQ/protobuf.
lodge_library(NAME pipeline
  SOURCES plan.cc normalizer.cc constraints.cc keyframes.cc genre.cc model.cc thread_pool.cc
          global_stage.cc segment.cc stitch.cc generate.cc numerics.cc job_record.cc
  PUBLIC_DEPS lodge::diffusion lodge::motion lodge::random lodge::nn lodge::bundle lodge::base
              Threads::Threads
  PRIVATE_DEPS nlohmann_json::nlohmann_json PkgConfig::SLEEF)
target_compile_options(lodge_pipeline PRIVATE -ffp-contract=off)
set_source_files_properties(job_record.cc PROPERTIES
  COMPILE_DEFINITIONS LODGE_VERSION="${PROJECT_VERSION}")
