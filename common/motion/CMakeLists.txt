# lodge_motion: rotations (pytorch3d 0.3.0), FK, exporters, video. Links base only (never
# ZeroMQ or protobuf).
lodge_library(NAME motion
  SOURCES rotation.cc skeleton.cc motion.cc fk.cc bvh.cc
  PUBLIC_DEPS lodge::base)
# Only explicit std::fma calls may fuse: the rotation math reproduces torch's evaluation order.
target_compile_options(lodge_motion PRIVATE -ffp-contract=off)
