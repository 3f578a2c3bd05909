# lodge_worker: the worker's socket thread and compute threads, the pipeline executor;
# lodge-worker the executable.
lodge_library(NAME worker
  SOURCES worker.cc worker_main.cc pipeline_executor.cc
  PUBLIC_DEPS lodge::transport lodge::pipeline_wire lodge::pipeline CLI11::CLI11
  PRIVATE_DEPS lodge::flags)

add_executable(lodge-worker main.cc)
target_link_libraries(lodge-worker PRIVATE lodge::worker lodge_warnings lodge_options)
install(TARGETS lodge-worker)
