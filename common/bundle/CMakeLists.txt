# lodge_bundle: the bundle file (safetensors) writer and mmap loader, the tensor-name table, the
# model config, random bundles and the torch checkpoint converter (`lodge convert`).
pkg_check_modules(YAML REQUIRED IMPORTED_TARGET yaml-0.1)  # libyaml-dev: training yaml (num_heads)
lodge_library(NAME bundle
  SOURCES
    bundle.cc
    bundle_writer.cc
    config.cc
    convert.cc
    pickle.cc
    random_bundle.cc
    safetensors.cc
    schedule_buffers.cc
    tensor_names.cc
    torch_file.cc
    yaml_config.cc
  PUBLIC_DEPS lodge::base
  PRIVATE_DEPS nlohmann_json::nlohmann_json PkgConfig::LIBZIP PkgConfig::YAML)
