add_executable(lodge
  main.cc
  convert_command.cc    # lodge convert
  features_command.cc   # lodge features
  generate_command.cc   # lodge generate
  export_commands.cc    # lodge export, lodge render
  skeleton_flags.cc     # --skeleton/--model/--export, shared
  flag_conventions.cc   # help groups, durations, genre names, deprecated spellings
  sampling_flags.cc     # --seed/--genre/--sampler/... of generate and submit
  job_commands.cc       # lodge submit/status/list/workers/cancel/wait/get/keygen
  bench_command.cc)     # lodge bench
target_compile_definitions(lodge PRIVATE LODGE_VERSION="${PROJECT_VERSION}")
target_include_directories(lodge PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(lodge PRIVATE
  CLI11::CLI11 nlohmann_json::nlohmann_json
  lodge::base lodge::flags lodge::bundle lodge::convert lodge::features lodge::motion lodge::motion_export lodge::pipeline lodge::transport
  lodge::pipeline_wire
  lodge::local_cluster
  lodge_warnings lodge_options)
# lodge eval (branch eval): the dance metrics.
target_sources(lodge PRIVATE eval_command.cc)
target_link_libraries(lodge PRIVATE lodge::eval)
install(TARGETS lodge)
