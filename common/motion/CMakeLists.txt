# lodge_motion: rotations (pytorch3d 0.3.0), FK, exporters, video. Links base only (never
# ZeroMQ or protobuf).
lodge_library(NAME motion
  SOURCES rotation.cc skeleton.cc motion.cc motion_checks.cc fk.cc bvh.cc npz.cc export.cc raster.cc scene.cc video.cc job_outputs.cc
  PUBLIC_DEPS lodge::base
  PRIVATE_DEPS PkgConfig::LIBZIP nlohmann_json::nlohmann_json)
# Only explicit std::fma calls may fuse: the rotation math reproduces torch's evaluation order.
target_compile_options(lodge_motion PRIVATE -ffp-contract=off)
