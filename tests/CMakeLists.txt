find_package(GTest REQUIRED)
include(GoogleTest)

# lodge_test(NAME <name> SOURCES ... LIBS ... [LABELS ...] [TIMEOUT s]
#            [TEST_LABELS "<gtest filter>=<label>[,<label>]" ...])
# One GoogleTest binary per area. Labels are per test: each TEST_LABELS entry gives the tests
# its gtest filter matches (e.g. "Suite.*:Other.Name") their own labels; the rest get LABELS
# (default: unit). Labels: unit | golden | integration | heavy. `heavy` tests (full-size models,
# soak tests) are excluded from the default run (`ctest -LE heavy`) and are run by hand.
function(lodge_test)
  cmake_parse_arguments(ARG "" "NAME;TIMEOUT" "SOURCES;LIBS;LABELS;TEST_LABELS" ${ARGN})
  if(NOT ARG_LABELS)
    set(ARG_LABELS unit)
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_LIBS} lodge_test_util GTest::gtest_main
                        lodge_warnings lodge_options)
  # gtest_discover_tests forwards PROPERTIES through a list, so a label list must be escaped.
  set(rest "")
  foreach(entry IN LISTS ARG_TEST_LABELS)
    string(REGEX MATCH "^([^=]+)=(.+)$" _ "${entry}")
    if(NOT CMAKE_MATCH_1)
      message(FATAL_ERROR "lodge_test(${ARG_NAME}): TEST_LABELS entry '${entry}' is not FILTER=LABELS")
    endif()
    set(filter "${CMAKE_MATCH_1}")
    string(REPLACE "," "\\;" labels "${CMAKE_MATCH_2}")
    gtest_discover_tests(${ARG_NAME} TEST_FILTER "${filter}"
      PROPERTIES LABELS "${labels}" TIMEOUT ${ARG_TIMEOUT} DISCOVERY_TIMEOUT 60)
    string(APPEND rest ":${filter}")
  endforeach()
  string(REPLACE ";" "\\;" labels "${ARG_LABELS}")
  if(rest)
    string(SUBSTRING "${rest}" 1 -1 rest)
    set(filter_args TEST_FILTER "-${rest}")
  else()
    set(filter_args "")
  endif()
  gtest_discover_tests(${ARG_NAME} ${filter_args}
    PROPERTIES LABELS "${labels}" TIMEOUT ${ARG_TIMEOUT}
    DISCOVERY_TIMEOUT 60)
endfunction()

add_subdirectory(util)
foreach(area base bundle nn audio chroma beat features motion diffusion pipeline cluster cli)
  add_subdirectory(${area})
endforeach()
add_subdirectory(eval)  # lodge eval: dance metrics (issue 13)
# Deployment: metrics endpoint, Prometheus, Slurm, container/Kubernetes manifests (issue 12).
add_subdirectory(deploy)
add_subdirectory(fuzz)  # fuzz targets' replay test (and the fuzzers with LODGE_BUILD_FUZZERS)
add_subdirectory(portable)  # SIMD dispatch levels, qemu runs (issue 10 item 5)
add_subdirectory(architecture)  # docs/architecture.md vs the CMake link graph (issue 14)
