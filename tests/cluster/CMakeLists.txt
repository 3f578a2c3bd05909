# Cluster tests: transport, scheduler/store (FakeClock), in-process cluster, multi-process
# fault tests (label integration). The fake pipeline is a test seam (fake_pipeline.h).
# Every cluster suite also carries the label `cluster`: .ci/sanitize runs `-L cluster` under
# ASan+UBSan and TSan, so a new suite here is covered without editing a name pattern.
lodge_library(NAME cluster_fakes
  SOURCES fake_pipeline.cc cluster_harness.cc
  PUBLIC_DEPS lodge::coordinator lodge::worker lodge::test_util)

add_executable(lodge_fake_coordinator fake_coordinator_main.cc)
target_link_libraries(lodge_fake_coordinator PRIVATE lodge_cluster_fakes lodge_warnings lodge_options)
add_executable(lodge_fake_worker fake_worker_main.cc)
target_link_libraries(lodge_fake_worker PRIVATE lodge_cluster_fakes lodge_warnings lodge_options)

lodge_test(NAME cluster_unit_test
  SOURCES scheduler_test.cc scheduler_global_test.cc transport_test.cc
    scale_structures_test.cc
  LIBS lodge_cluster_fakes SQLite::SQLite3
  LABELS unit cluster)

lodge_test(NAME cluster_inprocess_test
  SOURCES cluster_inprocess_test.cc
  LIBS lodge_cluster_fakes
  LABELS integration cluster TIMEOUT 120)

# cluster_process_test(NAME <name> LABELS ... TIMEOUT <s> [LIBS ...]): <name>.cc with the
# process harness, run against the real and the fake product executables.
function(cluster_process_test)
  cmake_parse_arguments(ARG "" "NAME;TIMEOUT" "LIBS;LABELS" ${ARGN})
  lodge_test(NAME ${ARG_NAME}
    SOURCES ${ARG_NAME}.cc process_cluster.cc subprocess.cc
    LIBS lodge_cluster_fakes ${ARG_LIBS}
    LABELS ${ARG_LABELS} TIMEOUT ${ARG_TIMEOUT})
  add_dependencies(${ARG_NAME} lodge_fake_coordinator lodge_fake_worker lodge lodge-coordinator
    lodge-worker)
  target_compile_definitions(${ARG_NAME} PRIVATE
    LODGE_FAKE_COORDINATOR_BIN="$<TARGET_FILE:lodge_fake_coordinator>"
    LODGE_FAKE_WORKER_BIN="$<TARGET_FILE:lodge_fake_worker>"
    LODGE_CLI_BIN="$<TARGET_FILE:lodge>"
    LODGE_COORDINATOR_BIN="$<TARGET_FILE:lodge-coordinator>"
    LODGE_WORKER_BIN="$<TARGET_FILE:lodge-worker>")
endfunction()

cluster_process_test(NAME cluster_process_test LABELS integration cluster TIMEOUT 120
  LIBS nlohmann_json::nlohmann_json)
# `--global-stage workers` (proto/README.md §5.7): real and fake processes.
cluster_process_test(NAME cluster_global_test LABELS integration cluster TIMEOUT 240)
# The fault suite (label faults): every defect of issue 11 with real processes (or real
# sockets in one process), each case ending byte-identical or FAILED with a clear reason.
cluster_process_test(NAME cluster_fault_test LABELS faults cluster TIMEOUT 240
  LIBS nlohmann_json::nlohmann_json SQLite::SQLite3)
# Retention (lodge delete/prune, --keep-finished, store shrinking, memory per finished job) and
# the durable numerics pin: part of the fault suite.
cluster_process_test(NAME cluster_retention_test LABELS faults cluster TIMEOUT 240
  LIBS SQLite::SQLite3)
# System faults: a network cut (network namespaces + veth) and full disks (tmpfs) for the
# outputs and the store; root only -- elsewhere each case is reported SKIPPED with the reason.
cluster_process_test(NAME cluster_system_fault_test LABELS faults cluster TIMEOUT 240)
# Load: 200 jobs, 4 clients, 2 workers, tiny random bundle (labels heavy + load: out of the
# default suite; run with `ctest --test-dir build -L load`).
cluster_process_test(NAME cluster_load_test LABELS heavy load TIMEOUT 900)

# The real pipeline in the cluster (tiny golden networks): byte-identical to Generate.
lodge_test(NAME cluster_pipeline_test
  SOURCES cluster_pipeline_test.cc
  LIBS lodge::local_cluster lodge_pipeline_testing
  LABELS integration cluster TIMEOUT 300)

# Smoke tests of the product executables' command lines.
# tests/util/expect_exit.sh: the exit code AND the message.
set(_expect "${PROJECT_SOURCE_DIR}/tests/util/expect_exit.sh")
add_test(NAME cluster.lodge-coordinator.has_help
  COMMAND ${_expect} 0 "--model" $<TARGET_FILE:lodge-coordinator> --help)
add_test(NAME cluster.lodge-worker.has_help
  COMMAND ${_expect} 0 "--connect" $<TARGET_FILE:lodge-worker> --help)
add_test(NAME cluster.lodge-worker.missing_model_fails
  COMMAND ${_expect} 1 "^lodge-worker: --model /nonexistent.safetensors: "
          $<TARGET_FILE:lodge-worker> --connect tcp://127.0.0.1:1 --model /nonexistent.safetensors)
# An unknown --log-level is a usage error (2) naming the flag and the allowed values, not a
# silent info (issue #15); checked before the model is opened.
set(_bad_level "--log-level: bogus not in \\{trace,debug,info,warn,error,off\\}")
add_test(NAME cluster.lodge-coordinator.unknown_log_level_fails
  COMMAND ${_expect} 2 "${_bad_level}"
          $<TARGET_FILE:lodge-coordinator> --model /nonexistent.safetensors --log-level bogus)
add_test(NAME cluster.lodge-worker.unknown_log_level_fails
  COMMAND ${_expect} 2 "${_bad_level}"
          $<TARGET_FILE:lodge-worker> --connect tcp://127.0.0.1:1 --model /nonexistent.safetensors
          --log-level bogus)
set_tests_properties(cluster.lodge-coordinator.has_help cluster.lodge-worker.has_help
  cluster.lodge-worker.missing_model_fails cluster.lodge-coordinator.unknown_log_level_fails
  cluster.lodge-worker.unknown_log_level_fails PROPERTIES LABELS unit)
