# lodge_transport: ZeroMQ + protobuf framing, the only common/ library that links them.
lodge_library(NAME transport
  SOURCES envelope.cc status_convert.cc tensor_convert.cc curve.cc client.cc
  PUBLIC_DEPS lodge::base lodge::proto cppzmq Threads::Threads)
