# lodge_convert: the offline side of the bundle file (`lodge convert`): the unpickler, the torch
# zip archive reader (libzip), the training-yaml reader (libyaml), checkpoint conversion, the
# checked bundle writer and random (untrained) bundles. Namespace lodge::bundle: these write
# bundles. Only the CLI, tests and benchmarks link it.
pkg_check_modules(YAML REQUIRED IMPORTED_TARGET yaml-0.1)  # libyaml-dev: training yaml (num_heads)
lodge_library(NAME convert
  SOURCES
    bundle_writer.cc
    convert.cc
    pickle.cc
    random_bundle.cc
    torch_file.cc
    yaml_config.cc
  PUBLIC_DEPS lodge::bundle lodge::base
  PRIVATE_DEPS nlohmann_json::nlohmann_json PkgConfig::LIBZIP PkgConfig::YAML)
