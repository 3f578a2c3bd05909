# lodge_motion: rotations (pytorch3d 0.3.0), the motion format and its checks, skeleton, FK.
# Links base only (never ZeroMQ, protobuf or libzip): the pipeline, hence every worker, links it.
# The file writers (BVH, npz, video, job outputs) are lodge_motion_export.
lodge_library(NAME motion
  SOURCES rotation.cc skeleton.cc motion.cc motion_checks.cc fk.cc
  PUBLIC_DEPS lodge::base)
# Only explicit std::fma calls may fuse: the rotation math reproduces torch's evaluation order.
target_compile_options(lodge_motion PRIVATE -ffp-contract=off)
