# lodge_bundle: the bundle file (safetensors) writer and mmap loader, the tensor-name table, the
# model config, random bundles and the torch checkpoint converter (`lodge convert`).
lodge_library(NAME bundle
  SOURCES
    bundle.cc
    bundle_writer.cc
    config.cc
    convert.cc
    random_bundle.cc
    safetensors.cc
    schedule_buffers.cc
    tensor_names.cc
  PUBLIC_DEPS lodge::base
  PRIVATE_DEPS nlohmann_json::nlohmann_json PkgConfig::LIBZIP)
