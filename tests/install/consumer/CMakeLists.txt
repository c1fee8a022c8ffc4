# SPDX-License-Identifier: Apache-2.0
# A project outside plumb that uses an installed plumb (tests/install/install_consumer_test.cmake
# builds it against a scratch prefix): find_package(plumb), one translation unit that includes
# every installed header, and a program that calls into each library.
cmake_minimum_required(VERSION 3.25)
project(plumb_consumer LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(plumb REQUIRED)
if(NOT PLUMB_INCLUDE_ROOT)
  message(FATAL_ERROR "pass -DPLUMB_INCLUDE_ROOT=<prefix>/include/plumb")
endif()

# #include of every installed header, in the spelling a user writes: "solver/x.h" etc. under
# include/plumb/, the generated LCM types "plumb/x.hpp" under include/plumb/proto/.
file(GLOB_RECURSE _headers RELATIVE ${PLUMB_INCLUDE_ROOT} ${PLUMB_INCLUDE_ROOT}/*.h)
file(GLOB _lcm RELATIVE ${PLUMB_INCLUDE_ROOT}/proto ${PLUMB_INCLUDE_ROOT}/proto/plumb/*.hpp)
list(SORT _headers)
set(_includes "")
foreach(h ${_headers} ${_lcm})
  string(APPEND _includes "#include \"${h}\"\n")
endforeach()
list(LENGTH _headers _n)
list(LENGTH _lcm _n_lcm)
message(STATUS "consumer: ${_n} installed headers and ${_n_lcm} LCM types in one translation unit")
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/all_headers.cc CONTENT
"// Generated: every header of the installed plumb.
${_includes}")

add_executable(consumer main.cc ${CMAKE_CURRENT_BINARY_DIR}/all_headers.cc)
target_link_libraries(consumer PRIVATE plumb::plumb_solver plumb::plumb_capture_backends
                                       plumb::plumb_daemon plumb::plumb_proto)
target_compile_options(consumer PRIVATE -Wall -Wextra -Wpedantic -Wno-unused-parameter -Werror)
