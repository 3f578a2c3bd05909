# lodge_worker: the worker's socket thread and compute threads (segment execution via a seam).
lodge_library(NAME worker
  SOURCES worker.cc worker_main.cc
  PUBLIC_DEPS lodge::transport CLI11::CLI11)
