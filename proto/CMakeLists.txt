# lodge_proto: the lodge.v1 wire protocol (generated code only). Spec: proto/README.md.
lodge_library(NAME proto
  SOURCES lodge/v1/common.proto lodge/v1/segment.proto lodge/v1/global.proto
    lodge/v1/worker.proto lodge/v1/client.proto
  PUBLIC_DEPS protobuf::libprotobuf)
protobuf_generate(TARGET lodge_proto LANGUAGE cpp
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PROTOC_OUT_DIR ${PROJECT_BINARY_DIR}/proto)
target_include_directories(lodge_proto PUBLIC $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/proto>)
