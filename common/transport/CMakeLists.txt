# lodge_transport: ZeroMQ + protobuf framing, the only common/ library that links them, and the
# lodge.v1 <-> pipeline struct conversions (pipeline itself never links ZeroMQ/protobuf).
lodge_library(NAME transport
  SOURCES envelope.cc status_convert.cc tensor_convert.cc curve.cc client.cc segment_convert.cc
    global_convert.cc keyframe_convert.cc job_spec_check.cc job_spec_convert.cc handshake_monitor.cc
  PUBLIC_DEPS lodge::base lodge::proto lodge::pipeline cppzmq Threads::Threads)
