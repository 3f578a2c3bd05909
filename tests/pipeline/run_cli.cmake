# Runs one `lodge` command line and checks its exit code, its stderr and (optionally) a file it
# must write. Used by the `lodge generate` CLI tests (tests/pipeline/CMakeLists.txt).
#   cmake -DCMD="<|-separated argv>" -DEXPECT_RC=<n|nonzero> [-DEXPECT_STDERR=<regex>]
#         [-DEXPECT_FILE=<path>] -P run_cli.cmake
string(REPLACE "|" ";" CMD "${CMD}")
execute_process(COMMAND ${CMD} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message(STATUS "exit code ${rc}\nstderr:\n${err}")
if(EXPECT_RC STREQUAL "nonzero")
  if(rc EQUAL 0)
    message(FATAL_ERROR "expected a non-zero exit code")
  endif()
elseif(NOT rc EQUAL EXPECT_RC)
  message(FATAL_ERROR "expected exit code ${EXPECT_RC}, got ${rc}")
endif()
if(DEFINED EXPECT_STDERR AND NOT err MATCHES "${EXPECT_STDERR}")
  message(FATAL_ERROR "stderr does not match '${EXPECT_STDERR}'")
endif()
if(DEFINED EXPECT_FILE AND NOT EXISTS "${EXPECT_FILE}")
  message(FATAL_ERROR "expected output file ${EXPECT_FILE}")
endif()
