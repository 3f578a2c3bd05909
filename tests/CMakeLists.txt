find_package(GTest REQUIRED)
include(GoogleTest)

# lodge_test(NAME <name> SOURCES ... LIBS ... [LABELS ...])
# One GoogleTest binary per area; every test in it gets the labels (default: unit).
# Labels: unit | golden | integration | heavy. `heavy` tests (full-size models, soak tests) are
# excluded from the default run (`ctest -LE heavy`) and are run by hand.
function(lodge_test)
  cmake_parse_arguments(ARG "" "NAME;TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  if(NOT ARG_LABELS)
    set(ARG_LABELS unit)
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  # gtest_discover_tests forwards PROPERTIES through a list, so a label list must be escaped.
  string(REPLACE ";" "\\;" labels "${ARG_LABELS}")
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_LIBS} lodge_test_util GTest::gtest_main
                        lodge_warnings lodge_options)
  gtest_discover_tests(${ARG_NAME}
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
