# SPDX-License-Identifier: Apache-2.0
# Helpers that give every plumb target the same warnings and register tests and benchmarks.

function(plumb_target_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wno-unused-parameter)
  if(PLUMB_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# plumb_add_gtest(SOURCE foo_test.cc LINK libs... [LABELS l...] [TIMEOUT s])
# One executable per test file; each TEST becomes its own ctest entry.
function(plumb_add_gtest)
  cmake_parse_arguments(ARG "" "SOURCE;TIMEOUT" "LINK;LABELS" ${ARGN})
  get_filename_component(name ${ARG_SOURCE} NAME_WE)
  if(NOT ARG_LABELS)
    set(ARG_LABELS unit)
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  add_executable(${name} ${ARG_SOURCE})
  target_link_libraries(${name} PRIVATE ${ARG_LINK} GTest::gtest GTest::gtest_main)
  plumb_target_warnings(${name})
  gtest_discover_tests(${name}
    DISCOVERY_MODE PRE_TEST
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
    PROPERTIES LABELS "${ARG_LABELS}" TIMEOUT ${ARG_TIMEOUT}
               # One variable per property: a list-valued ENVIRONMENT does not survive the
               # discovery script (its ';' splits the property list).
               ENVIRONMENT "PLUMB_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
               ENVIRONMENT_MODIFICATION "PLUMB_BINARY_DIR=set:${PROJECT_BINARY_DIR}")
endfunction()

# plumb_add_benchmark(SOURCE foo_benchmark.cc LINK libs...)
function(plumb_add_benchmark)
  if(NOT PLUMB_BUILD_BENCHMARKS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "SOURCE" "LINK" ${ARGN})
  get_filename_component(name ${ARG_SOURCE} NAME_WE)
  add_executable(${name} ${ARG_SOURCE})
  target_link_libraries(${name} PRIVATE ${ARG_LINK} benchmark::benchmark)
  plumb_target_warnings(${name})
  set_property(GLOBAL APPEND PROPERTY PLUMB_BENCHMARKS ${name})
endfunction()

# plumb_install_public_headers(HEADERS a.h sub/b.h ...)
# The public headers of the current folder (paths relative to it): installed under
# include/plumb/<folder>/ and recorded in the global property PLUMB_PUBLIC_HEADERS for the
# install test (tests/install/). A header not listed is internal and never installed, so a new
# header stays internal until someone decides otherwise; a listed header may include public
# headers and third-party ones only (the install test builds a consumer of all of them).
function(plumb_install_public_headers)
  cmake_parse_arguments(ARG "" "" "HEADERS" ${ARGN})
  file(RELATIVE_PATH folder ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR})
  foreach(h ${ARG_HEADERS})
    if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${h})
      message(FATAL_ERROR "${folder}/CMakeLists.txt: public header ${h} does not exist")
    endif()
    if(h MATCHES "_test(_util|_support)?\\.h$")
      message(FATAL_ERROR "${folder}/CMakeLists.txt: ${h} is a test helper, never public")
    endif()
    get_filename_component(sub ${h} DIRECTORY)
    install(FILES ${h} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/plumb/${folder}/${sub})
    set_property(GLOBAL APPEND PROPERTY PLUMB_PUBLIC_HEADERS ${folder}/${h})
  endforeach()
endfunction()

# plumb_glob_folder(DIRS . sub ... SOURCES var TESTS var BENCHMARKS var)
# Sorts the *.cc of folders (relative to the current one) into library sources, tests
# (*_test.cc) and benchmarks (*_benchmark.cc); *_main.cc files belong to no library.
function(plumb_glob_folder)
  cmake_parse_arguments(ARG "" "SOURCES;TESTS;BENCHMARKS" "DIRS" ${ARGN})
  set(sources)
  set(tests)
  set(benchmarks)
  foreach(dir ${ARG_DIRS})
    file(GLOB found CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*.cc)
    foreach(f ${found})
      if(f MATCHES "_test\\.cc$")
        list(APPEND tests ${f})
      elseif(f MATCHES "_benchmark\\.cc$")
        list(APPEND benchmarks ${f})
      elseif(NOT f MATCHES "_main\\.cc$")
        list(APPEND sources ${f})
      endif()
    endforeach()
  endforeach()
  set(${ARG_SOURCES} ${sources} PARENT_SCOPE)
  set(${ARG_TESTS} ${tests} PARENT_SCOPE)
  set(${ARG_BENCHMARKS} ${benchmarks} PARENT_SCOPE)
endfunction()

# plumb_add_tests_and_benchmarks(TESTS a_test.cc ... BENCHMARKS b_benchmark.cc ... LINK libs...)
# One gtest per test file (when PLUMB_BUILD_TESTS) and one benchmark per benchmark file.
function(plumb_add_tests_and_benchmarks)
  cmake_parse_arguments(ARG "" "" "TESTS;BENCHMARKS;LINK" ${ARGN})
  if(PLUMB_BUILD_TESTS)
    foreach(t ${ARG_TESTS})
      plumb_add_gtest(SOURCE ${t} LINK ${ARG_LINK})
    endforeach()
  endif()
  foreach(b ${ARG_BENCHMARKS})
    plumb_add_benchmark(SOURCE ${b} LINK ${ARG_LINK})
  endforeach()
endfunction()

# plumb_add_folder_library(NAME plumb_x DIRS . sub ... LINK_PUBLIC ... LINK_PRIVATE ...
#                          [PUBLIC_HEADERS a.h sub/b.h ...])
# Globs the library sources of a folder (plumb_glob_folder) and registers one gtest per
# *_test.cc and one benchmark per *_benchmark.cc; installs the library and its PUBLIC_HEADERS
# (plumb_install_public_headers).
function(plumb_add_folder_library)
  cmake_parse_arguments(ARG "" "NAME" "DIRS;LINK_PUBLIC;LINK_PRIVATE;TEST_LINK;PUBLIC_HEADERS"
                        ${ARGN})
  plumb_glob_folder(DIRS ${ARG_DIRS} SOURCES sources TESTS tests BENCHMARKS benchmarks)
  add_library(${ARG_NAME} ${sources})
  add_library(plumb::${ARG_NAME} ALIAS ${ARG_NAME})
  target_include_directories(${ARG_NAME} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/plumb>)
  target_link_libraries(${ARG_NAME} PUBLIC ${ARG_LINK_PUBLIC} PRIVATE ${ARG_LINK_PRIVATE})
  set_target_properties(${ARG_NAME} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  plumb_target_warnings(${ARG_NAME})
  install(TARGETS ${ARG_NAME} EXPORT plumbTargets)
  plumb_install_public_headers(HEADERS ${ARG_PUBLIC_HEADERS})
  plumb_add_tests_and_benchmarks(TESTS ${tests} BENCHMARKS ${benchmarks}
                                 LINK ${ARG_NAME} ${ARG_TEST_LINK})
endfunction()
