# CLI smoke tests (the cmake_template pattern).
add_test(NAME cli.lodge.has_help COMMAND lodge --help)
add_test(NAME cli.lodge.version_matches COMMAND lodge --version)
set_tests_properties(cli.lodge.version_matches PROPERTIES PASS_REGULAR_EXPRESSION "${PROJECT_VERSION}")
add_test(NAME cli.lodge.unknown_subcommand_fails COMMAND lodge no-such-command)
set_tests_properties(cli.lodge.unknown_subcommand_fails PROPERTIES WILL_FAIL TRUE)
set_tests_properties(cli.lodge.has_help cli.lodge.version_matches cli.lodge.unknown_subcommand_fails
  PROPERTIES LABELS unit)
