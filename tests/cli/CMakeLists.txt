# CLI smoke tests (the cmake_template pattern).
add_test(NAME cli.lodge.has_help COMMAND lodge --help)
add_test(NAME cli.lodge.version_matches COMMAND lodge --version)
set_tests_properties(cli.lodge.version_matches PROPERTIES PASS_REGULAR_EXPRESSION "${PROJECT_VERSION}")
add_test(NAME cli.lodge.unknown_subcommand_fails COMMAND lodge no-such-command)
set_tests_properties(cli.lodge.unknown_subcommand_fails PROPERTIES WILL_FAIL TRUE)
set_tests_properties(cli.lodge.has_help cli.lodge.version_matches cli.lodge.unknown_subcommand_fails
  PROPERTIES LABELS unit)

# lodge features (branch features): a golden clip succeeds and writes F.npy + F.json; bad input
# and an unsupported --librosa-compat fail with a message naming the file / flag.
set(_lodge_feat_clip "${LODGE_TEST_DATA_DIR}/golden/features/audio/click120.wav")
add_test(NAME cli.features.writes_npy_and_json
  COMMAND sh -c "lodge=\"$1\"; out=\"$2\"; rm -f \"$out.npy\" \"$out.json\" && \"$lodge\" features \"$3\" -o \"$out.npy\" && test -s \"$out.npy\" && grep -q '\"librosa_compat\": \"0.7.2\"' \"$out.json\" && grep -q '\"tempo_bpm\": 120' \"$out.json\""
          sh $<TARGET_FILE:lodge> ${CMAKE_CURRENT_BINARY_DIR}/click120_features ${_lodge_feat_clip})
add_test(NAME cli.features.missing_file_fails COMMAND lodge features /nonexistent/song.wav -o ${CMAKE_CURRENT_BINARY_DIR}/x.npy)
set_tests_properties(cli.features.missing_file_fails PROPERTIES
  PASS_REGULAR_EXPRESSION "lodge features: .*/nonexistent/song.wav")
add_test(NAME cli.features.bad_librosa_compat_fails
  COMMAND lodge features ${_lodge_feat_clip} -o ${CMAKE_CURRENT_BINARY_DIR}/y.npy --librosa-compat 0.10.2)
set_tests_properties(cli.features.bad_librosa_compat_fails PROPERTIES
  PASS_REGULAR_EXPRESSION "--librosa-compat: 0.10.2 not in")
set_tests_properties(cli.features.writes_npy_and_json cli.features.missing_file_fails
  cli.features.bad_librosa_compat_fails PROPERTIES LABELS unit)

# The user surface (issue #15): --help of every subcommand, global flags anywhere, old spellings,
# durations, messages. Runs the built `lodge`; no coordinator, no model.
lodge_test(NAME cli_surface_test
  SOURCES cli_surface_test.cc
  LIBS lodge::base
  LABELS unit)
target_compile_definitions(cli_surface_test PRIVATE LODGE_CLI_PATH="$<TARGET_FILE:lodge>")
add_dependencies(cli_surface_test lodge)
