# lodge_transport: ZeroMQ + protobuf framing, the only common/ library that links them. It knows
# no pipeline structs: their lodge.v1 conversions are lodge_pipeline_wire (common/pipeline_wire).
lodge_library(NAME transport
  SOURCES envelope.cc status_convert.cc tensor_convert.cc curve.cc client.cc handshake_monitor.cc
  PUBLIC_DEPS lodge::base lodge::proto cppzmq Threads::Threads)
