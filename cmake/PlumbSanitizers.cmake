# SPDX-License-Identifier: Apache-2.0
# Sanitizer and libFuzzer builds: PLUMB_SANITIZE instruments every plumb target (a separate build
# folder, e.g. build-asan); PLUMB_BUILD_FUZZERS adds the libFuzzer targets of tests/fuzz (clang
# only) and instruments all code for coverage so that the fuzzers see inside the parsers.

option(PLUMB_BUILD_FUZZERS "libFuzzer targets of tests/fuzz (clang; implies sanitizers)" OFF)
set(PLUMB_SANITIZE "" CACHE STRING
    "Sanitizers for every target, e.g. address,undefined (empty: none; fuzzers: address,undefined)")

if(PLUMB_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "PLUMB_BUILD_FUZZERS needs clang (libFuzzer), not "
                        "${CMAKE_CXX_COMPILER_ID}: configure a separate build folder with "
                        "-DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_C_COMPILER=clang-14 (tools/fuzz.sh)")
  endif()
  if(NOT PLUMB_SANITIZE)
    set(PLUMB_SANITIZE address,undefined CACHE STRING "" FORCE)
  endif()
endif()

if(PLUMB_SANITIZE)
  # Every report is fatal (a test or fuzz run fails on the first one); frame pointers keep the
  # stack traces of reports whole.
  add_compile_options(-fsanitize=${PLUMB_SANITIZE} -fno-sanitize-recover=all
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${PLUMB_SANITIZE} -fno-sanitize-recover=all)
  message(STATUS "plumb: sanitizers ${PLUMB_SANITIZE}")
endif()
if(PLUMB_BUILD_FUZZERS)
  # Coverage instrumentation of everything (libFuzzer's runtime is linked into the fuzzers only;
  # other executables get the sanitizer runtime's no-op hooks).
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
