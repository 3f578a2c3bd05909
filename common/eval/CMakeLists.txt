# lodge_eval: the dance metrics of the LODGE / Bailando / EDGE evaluators (kinetic and
# geometric features, FID, diversity, BAS, PFC, foot skating) and `lodge eval`'s dataset
# scoring. Links motion (FK) and features/beat (music beats); never ZeroMQ or protobuf.
lodge_library(NAME eval
  SOURCES joints.cc kinetic.cc geometric.cc fid.cc beat_align.cc foot.cc evaluate.cc
  PUBLIC_DEPS lodge::base lodge::motion
  PRIVATE_DEPS lodge::features lodge::beat lodge::audio Eigen3::Eigen Threads::Threads)
# Reproduces numpy's float32 arithmetic operation by operation: no FMA contraction.
target_compile_options(lodge_eval PRIVATE -ffp-contract=off)
