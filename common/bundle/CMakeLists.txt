# lodge_bundle: the run-time side of the bundle file: the safetensors mmap loader (and the plain
# safetensors writer it shares its format code with), the model config, the tensor-name table
# and the schedule buffers. Workers and the coordinator link this, never libzip or libyaml
# (the checkpoint converter is lodge_convert, common/convert).
lodge_library(NAME bundle
  SOURCES
    bundle.cc
    config.cc
    safetensors.cc
    schedule_buffers.cc
    tensor_names.cc
  PUBLIC_DEPS lodge::base
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
