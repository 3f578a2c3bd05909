# INTERFACE targets that every lodge target links PRIVATE, so flags never leak to dependents.

add_library(lodge_warnings INTERFACE)
target_compile_options(lodge_warnings INTERFACE
  -Wall -Wextra            # the baseline
  -Wpedantic               # stay within ISO C++
  -Wshadow                 # a local hiding a member or outer variable is a classic bug
  -Wnon-virtual-dtor       # polymorphic deletion through a base pointer
  -Wcast-align -Wunused -Woverloaded-virtual
  -Wimplicit-fallthrough -Wformat=2
  # GCC 12 reports hundreds of false "may be used uninitialized" inside Eigen's AVX-512 packet
  # code (Eigen/src/Core/arch/AVX512) with -march=native; they hide real warnings.
  $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
if(LODGE_WARNINGS_AS_ERRORS OR LODGE_WERROR)
  target_compile_options(lodge_warnings INTERFACE -Werror)
endif()

add_library(lodge_options INTERFACE)
if(LODGE_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "LODGE_BUILD_FUZZERS needs clang (libFuzzer): CC=clang CXX=clang++")
  endif()
  # Every library gets coverage instrumentation; the fuzz executables link the libFuzzer main.
  set(LODGE_ENABLE_ASAN ON)
  set(LODGE_ENABLE_UBSAN ON)
  target_compile_options(lodge_options INTERFACE -fsanitize=fuzzer-no-link)
endif()
if(LODGE_ENABLE_TSAN)
  if(LODGE_ENABLE_ASAN)
    message(FATAL_ERROR "LODGE_ENABLE_TSAN and LODGE_ENABLE_ASAN cannot be combined")
  endif()
  target_compile_options(lodge_options INTERFACE -fsanitize=thread -fno-omit-frame-pointer)
  target_link_options(lodge_options INTERFACE -fsanitize=thread)
endif()
if(LODGE_NATIVE)
  target_compile_options(lodge_options INTERFACE -march=native)
else()
  # The portable baseline (SSE4.2, POPCNT; every x86-64 server CPU since 2009).
  target_compile_options(lodge_options INTERFACE -march=x86-64-v2)
endif()
if(LODGE_ENABLE_ASAN)
  target_compile_options(lodge_options INTERFACE -fsanitize=address -fno-omit-frame-pointer)
  target_link_options(lodge_options INTERFACE -fsanitize=address)
endif()
if(LODGE_ENABLE_UBSAN)
  target_compile_options(lodge_options INTERFACE -fsanitize=undefined -fno-sanitize-recover=all)
  target_link_options(lodge_options INTERFACE -fsanitize=undefined)
endif()

# lodge_library(NAME <name> SOURCES ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# Declares lodge_<name> with alias lodge::<name>; includes are rooted at the project root, so
# code includes "common/base/status.h".
function(lodge_library)
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(lodge_${ARG_NAME} STATIC ${ARG_SOURCES})
  add_library(lodge::${ARG_NAME} ALIAS lodge_${ARG_NAME})
  set_property(GLOBAL APPEND PROPERTY LODGE_LIBRARIES ${ARG_NAME})  # tests/architecture
  target_include_directories(lodge_${ARG_NAME} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}>)
  target_link_libraries(lodge_${ARG_NAME}
    PUBLIC ${ARG_PUBLIC_DEPS}
    PRIVATE lodge_warnings lodge_options ${ARG_PRIVATE_DEPS})
  # Sanitizer flags must reach dependents' link lines too.
  if(LODGE_ENABLE_ASAN OR LODGE_ENABLE_UBSAN OR LODGE_ENABLE_TSAN OR LODGE_BUILD_FUZZERS)
    target_link_libraries(lodge_${ARG_NAME} PUBLIC lodge_options)
  endif()
endfunction()
