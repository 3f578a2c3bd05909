# lodge_local_cluster: coordinator + K workers in one process over inproc:// (single machine).
lodge_library(NAME local_cluster
  SOURCES local_cluster.cc
  PUBLIC_DEPS lodge::coordinator lodge::worker)
