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
  set(groups "")
  set(others "")
  foreach(entry IN LISTS ARG_TEST_LABELS)
    string(REGEX MATCH "^([^=]+)=(.+)$" _ "${entry}")
    if(NOT CMAKE_MATCH_1)
      message(FATAL_ERROR "lodge_test(${ARG_NAME}): TEST_LABELS '${entry}' is not FILTER=LABELS")
    endif()
    string(REPLACE "," ";" labels "${CMAKE_MATCH_2}")
    list(LENGTH groups n)
    _lodge_test_group(${ARG_NAME} g${n} "${CMAKE_MATCH_1}" "${labels}" ${ARG_TIMEOUT})
    list(APPEND groups g${n})
    string(APPEND others ":${CMAKE_MATCH_1}")
  endforeach()
  if(others)
    string(SUBSTRING "${others}" 1 -1 others)
    set(others "-${others}")
  else()
    set(others "*")
  endif()
  _lodge_test_group(${ARG_NAME} rest "${others}" "${ARG_LABELS}" ${ARG_TIMEOUT})
endfunction()

# The tests of `target` that `filter` selects, labelled `labels` (a list). gtest_discover_tests
# cannot pass a list through PROPERTIES (CMake 3.25 splits it), so the labels are set by a
# ctest include file run after the discovered tests' own.
function(_lodge_test_group target group filter labels timeout)
  set(list_var ${target}_${group}_TESTS)
  gtest_discover_tests(${target} TEST_FILTER "${filter}" TEST_LIST ${list_var}
    PROPERTIES TIMEOUT ${timeout} DISCOVERY_TIMEOUT 60)
  set(file ${CMAKE_CURRENT_BINARY_DIR}/${target}_${group}_labels.cmake)
  file(WRITE ${file} "if(${list_var})\n  set_tests_properties(\${${list_var}} PROPERTIES LABELS \"${labels}\")\nendif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${file})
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
