add_executable(lodge
  main.cc
  convert_command.cc
  features_command.cc
  generate_command.cc
  export_commands.cc
  job_commands.cc)
target_compile_definitions(lodge PRIVATE LODGE_VERSION="${PROJECT_VERSION}")
target_include_directories(lodge PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(lodge PRIVATE CLI11::CLI11 lodge::base lodge::bundle lodge::motion
                      lodge_warnings lodge_options)
target_link_libraries(lodge PRIVATE CLI11::CLI11 lodge::base lodge_warnings lodge_options)
target_link_libraries(lodge PRIVATE lodge::features nlohmann_json::nlohmann_json)  # lodge features
target_link_libraries(lodge PRIVATE CLI11::CLI11 lodge::base lodge::bundle lodge_warnings lodge_options)
target_link_libraries(lodge PRIVATE lodge::pipeline)  # lodge generate
install(TARGETS lodge)
target_link_libraries(lodge PRIVATE lodge::transport nlohmann_json::nlohmann_json)  # job commands
