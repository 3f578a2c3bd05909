# lodge_coordinator: job store (SQLite), worker registry, scheduler, the broker loop.
lodge_library(NAME coordinator
  SOURCES job_store.cc worker_registry.cc scheduler.cc planner_pool.cc coordinator.cc
    coordinator_main.cc
  PUBLIC_DEPS lodge::transport CLI11::CLI11
  PRIVATE_DEPS SQLite::SQLite3)
