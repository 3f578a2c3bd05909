# CLI smoke tests (the cmake_template pattern). tests/util/expect_exit.sh pins the exit code AND
# the message (CTest's PASS_REGULAR_EXPRESSION ignores the exit code, WILL_FAIL passes a crash).
set(_expect "${PROJECT_SOURCE_DIR}/tests/util/expect_exit.sh")
add_test(NAME cli.lodge.has_help COMMAND ${_expect} 0 "features" $<TARGET_FILE:lodge> --help)
add_test(NAME cli.lodge.version_matches
  COMMAND ${_expect} 0 "^${PROJECT_VERSION}$" $<TARGET_FILE:lodge> --version)
add_test(NAME cli.lodge.unknown_subcommand_fails
  COMMAND ${_expect} 2 "no-such-command|subcommand" $<TARGET_FILE:lodge> no-such-command)
set_tests_properties(cli.lodge.has_help cli.lodge.version_matches cli.lodge.unknown_subcommand_fails
  PROPERTIES LABELS unit)

# lodge features (branch features): a golden clip succeeds and writes F.npy + F.json; bad input
# and an unsupported --librosa-compat fail with a message naming the file / flag.
set(_lodge_feat_clip "${LODGE_TEST_DATA_DIR}/golden/features/audio/click120.wav")
add_test(NAME cli.features.writes_npy_and_json
  COMMAND sh -c "lodge=\"$1\"; out=\"$2\"; rm -f \"$out.npy\" \"$out.json\" && \"$lodge\" features \"$3\" -o \"$out.npy\" && test -s \"$out.npy\" && grep -q '\"librosa_compat\": \"0.7.2\"' \"$out.json\" && grep -q '\"tempo_bpm\": 120' \"$out.json\""
          sh $<TARGET_FILE:lodge> ${CMAKE_CURRENT_BINARY_DIR}/click120_features ${_lodge_feat_clip})
add_test(NAME cli.features.missing_file_fails
  COMMAND ${_expect} 1 "lodge features: .*/nonexistent/song.wav"
          $<TARGET_FILE:lodge> features /nonexistent/song.wav -o ${CMAKE_CURRENT_BINARY_DIR}/x.npy)
add_test(NAME cli.features.bad_librosa_compat_fails
  COMMAND ${_expect} 2 "--librosa-compat: 0.10.2 not in"
          $<TARGET_FILE:lodge> features ${_lodge_feat_clip} -o ${CMAKE_CURRENT_BINARY_DIR}/y.npy
          --librosa-compat 0.10.2)
set_tests_properties(cli.features.writes_npy_and_json cli.features.missing_file_fails
  cli.features.bad_librosa_compat_fails PROPERTIES LABELS unit)

# The user surface (issue #15): --help of every subcommand, global flags anywhere, old spellings,
# durations, messages. Runs the built `lodge`, and lodge-coordinator / lodge-worker for their
# flags and messages only (each fails on a missing model before it listens or connects).
lodge_test(NAME cli_surface_test
  SOURCES cli_surface_test.cc
  LIBS lodge::base
  LABELS unit)
target_compile_definitions(cli_surface_test PRIVATE LODGE_CLI_PATH="$<TARGET_FILE:lodge>"
  LODGE_COORDINATOR_PATH="$<TARGET_FILE:lodge-coordinator>"
  LODGE_WORKER_PATH="$<TARGET_FILE:lodge-worker>")
add_dependencies(cli_surface_test lodge lodge-coordinator lodge-worker)

# lodge bench (issue #10) on a tiny random bundle: the JSON names every figure the issue asks
# for, both GEMM ceilings and both shares. Structure only: timings live in the bench, not here.
add_test(NAME cli.bench.json_names_every_figure
  COMMAND sh -c "lodge=\"$1\"; b=\"$2\"; \"$lodge\" convert --random --preset tiny -o \"$b\" 2>/dev/null && \"$lodge\" bench -m \"$b\" --threads 1 --skip-dance --iters 1 --json > \"$b.json\" 2>/dev/null && for k in gemm_ceiling_gflops gemm_ceiling_hot_gflops global_gemm_ceiling_gflops local_forward global_forward share_of_ceiling share_of_hot_ceiling features gemm; do grep -q \"\\\"$k\\\"\" \"$b.json\" || { echo \"missing $k\"; exit 1; }; done"
          sh $<TARGET_FILE:lodge> ${CMAKE_CURRENT_BINARY_DIR}/bench_tiny.safetensors)
set_tests_properties(cli.bench.json_names_every_figure PROPERTIES LABELS unit TIMEOUT 120)
