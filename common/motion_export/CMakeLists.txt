# lodge_motion_export: a motion's files -- BVH, SMPL-X npz (libzip), joints, the video render
# (the ffmpeg CLI at run time) and a finished job's output directory. Linked by the CLI and the
# coordinator, never by workers, which compute windows and write no files.
lodge_library(NAME motion_export
  SOURCES bvh.cc npz.cc export.cc raster.cc scene.cc video.cc job_outputs.cc
  PUBLIC_DEPS lodge::motion lodge::base
  PRIVATE_DEPS PkgConfig::LIBZIP nlohmann_json::nlohmann_json)
# As lodge_motion: the exporters' rotation conversions keep torch's evaluation order.
target_compile_options(lodge_motion_export PRIVATE -ffp-contract=off)
