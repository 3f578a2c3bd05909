# lodge_coordinator: job store (SQLite), worker registry, scheduler, the broker loop, the
# pipeline backend; lodge-coordinator the executable.
lodge_library(NAME coordinator
  SOURCES job_store.cc worker_registry.cc scheduler.cc finish_job.cc background_pool.cc coordinator.cc
    coordinator_main.cc pipeline_backend.cc scheduler_counts.cc metrics.cc metrics_server.cc
    shared_input.cc store_lock.cc numerics_pin.cc retention.cc scheduler_global.cc list_page.cc
  PUBLIC_DEPS lodge::transport lodge::pipeline_wire lodge::pipeline lodge::motion_export CLI11::CLI11
  PRIVATE_DEPS lodge::flags SQLite::SQLite3 nlohmann_json::nlohmann_json)

add_executable(lodge-coordinator main.cc)
target_link_libraries(lodge-coordinator PRIVATE lodge::coordinator lodge_warnings lodge_options)
install(TARGETS lodge-coordinator)
