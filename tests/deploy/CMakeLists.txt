# Deployment tests: the coordinator's metrics endpoint (unit), a real Prometheus scraping a real
# cluster (integration), a real Slurm cluster on localhost running deploy/slurm (label slurm),
# the Kubernetes manifests / compose file / Dockerfile against the binaries' flags (unit).
# Tests that need a system binary that is missing exit 77 (SKIP_RETURN_CODE: ctest shows
# "Skipped" with the reason in the log), never pass silently.
lodge_test(NAME deploy_metrics_test SOURCES metrics_test.cc LIBS lodge::coordinator LABELS unit)

find_package(Python3 COMPONENTS Interpreter REQUIRED)
set(_deploy_bins --lodge $<TARGET_FILE:lodge> --coordinator $<TARGET_FILE:lodge-coordinator>
  --worker $<TARGET_FILE:lodge-worker>)

# Prometheus (Debian's binary) scrapes a real coordinator during a job.
add_test(NAME deploy.prometheus_scrapes_coordinator
  COMMAND Python3::Interpreter -B ${CMAKE_CURRENT_SOURCE_DIR}/prometheus_test.py ${_deploy_bins}
    --work-dir ${CMAKE_CURRENT_BINARY_DIR}/prometheus)
set_tests_properties(deploy.prometheus_scrapes_coordinator PROPERTIES
  LABELS integration TIMEOUT 120 SKIP_RETURN_CODE 77 RESOURCE_LOCK lodge_deploy_daemons)

# A real Slurm cluster on localhost runs deploy/slurm/lodge-batch.sbatch.
add_test(NAME deploy.slurm_batch_matches_generate
  COMMAND Python3::Interpreter -B ${CMAKE_CURRENT_SOURCE_DIR}/slurm_test.py ${_deploy_bins}
    --sbatch-script ${PROJECT_SOURCE_DIR}/deploy/slurm/lodge-batch.sbatch
    --work-dir ${CMAKE_CURRENT_BINARY_DIR}/slurm)
set_tests_properties(deploy.slurm_batch_matches_generate PROPERTIES
  LABELS slurm TIMEOUT 300 SKIP_RETURN_CODE 77 RESOURCE_LOCK lodge_deploy_daemons)

# A bad --metrics-bind fails before the model loads: exit 2, the flag and the value named.
add_test(NAME deploy.coordinator.bad_metrics_bind_fails
  COMMAND sh -c "\"$0\" --model /nonexistent.safetensors --metrics-bind nope 2>&1; echo \"rc=$?\""
          $<TARGET_FILE:lodge-coordinator>)
set_tests_properties(deploy.coordinator.bad_metrics_bind_fails PROPERTIES LABELS unit
  PASS_REGULAR_EXPRESSION
    "lodge-coordinator: --metrics-bind nope: expected HOST:PORT\nrc=2")

# Kubernetes manifests, compose file and Dockerfile against the binaries' --help and a running
# coordinator's /metrics and /healthz.
add_test(NAME deploy.manifests_match_binaries
  COMMAND Python3::Interpreter -B ${CMAKE_CURRENT_SOURCE_DIR}/manifests_test.py ${_deploy_bins}
    --source-dir ${PROJECT_SOURCE_DIR} --work-dir ${CMAKE_CURRENT_BINARY_DIR}/manifests)
set_tests_properties(deploy.manifests_match_binaries PROPERTIES
  LABELS unit TIMEOUT 60 SKIP_RETURN_CODE 77)

# The image built for real (podman/docker), both entrypoints run. Heavy: compiles everything.
add_test(NAME deploy.container_image_builds
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/container_build_test.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(deploy.container_image_builds PROPERTIES
  LABELS "heavy;container" TIMEOUT 7200 SKIP_RETURN_CODE 77)

# Scheduler::Counts + MetricsHook over the real scheduler (the cluster tests' fake pipeline).
lodge_test(NAME deploy_scheduler_counts_test SOURCES scheduler_counts_test.cc
  LIBS lodge_cluster_fakes LABELS unit)
