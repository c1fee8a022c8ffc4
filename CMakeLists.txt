# SPDX-License-Identifier: Apache-2.0
# plumb: camera-network calibration from a swinging bead string.
cmake_minimum_required(VERSION 3.25)
project(plumb VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
# RelWithDebInfo keeps line tables only (gcc -g1, after CMake's -g): backtraces and profiles keep
# file:line, while the full debug information of the Ceres and Eigen templates made objects 8x
# larger and the compile ~45 % slower (network_bundle.cc: 47 s of CPU with -g, 31 s with -g1).
# Use Debug for a debugger session.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  add_compile_options($<$<CONFIG:RelWithDebInfo>:-g1>)
endif()

list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)
option(PLUMB_WERROR "Treat compiler warnings as errors" OFF)
option(PLUMB_BUILD_TESTS "Build unit and integration tests" ON)
option(PLUMB_BUILD_BENCHMARKS "Build Google Benchmark targets" ON)
include(PlumbSanitizers)
include(PlumbDependencies)
include(PlumbHelpers)


enable_testing()

# Install components: `dev` (libraries, headers, LCM types, the CMake package) and `runtime`
# (plumbd, plumb, the unit, the config: the Debian package of cmake/PlumbPackaging.cmake).
set(CMAKE_INSTALL_DEFAULT_COMPONENT_NAME dev)
add_subdirectory(proto)
add_subdirectory(solver)
add_subdirectory(capture)
add_subdirectory(daemon)
set(CMAKE_INSTALL_DEFAULT_COMPONENT_NAME runtime)
add_subdirectory(tools)
set(CMAKE_INSTALL_DEFAULT_COMPONENT_NAME dev)
if(PLUMB_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(PLUMB_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()

# The layering of DESIGN.md / ARCHITECTURE.md, checked on every test run.
add_test(NAME architecture_layering
         COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR}
                 -P ${PROJECT_SOURCE_DIR}/cmake/CheckLayering.cmake)
set_tests_properties(architecture_layering PROPERTIES LABELS "unit")

find_program(CLANG_FORMAT_EXECUTABLE clang-format)
if(CLANG_FORMAT_EXECUTABLE)
  add_test(NAME format_check COMMAND ${PROJECT_SOURCE_DIR}/tools/check_format.sh)
  set_tests_properties(format_check PROPERTIES LABELS "unit")
endif()

include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/plumbConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/plumbConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/plumb)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/plumbConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/plumbConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/plumbConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/plumb)
install(EXPORT plumbTargets NAMESPACE plumb:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/plumb)

# The installed package as a user sees it: exactly the public headers (PUBLIC_HEADERS of each
# folder), each self-contained, and a consumer project that builds and links against them.
if(PLUMB_BUILD_TESTS)
  get_property(_public_headers GLOBAL PROPERTY PLUMB_PUBLIC_HEADERS)
  list(JOIN _public_headers "\n" _lines)
  file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/public_headers.txt CONTENT "${_lines}\n")
  add_test(NAME install_consumer
           COMMAND ${CMAKE_COMMAND} -DBUILD=${PROJECT_BINARY_DIR}
                   -DWORK=${PROJECT_BINARY_DIR}/install_consumer_test
                   -DCONSUMER=${PROJECT_SOURCE_DIR}/tests/install/consumer
                   -DPUBLIC_HEADERS=${CMAKE_CURRENT_BINARY_DIR}/public_headers.txt
                   -DGENERATOR=${CMAKE_GENERATOR} -DCXX=${CMAKE_CXX_COMPILER}
                   -DC=${CMAKE_C_COMPILER}
                   -P ${PROJECT_SOURCE_DIR}/tests/install/install_consumer_test.cmake)
  set_tests_properties(install_consumer PROPERTIES LABELS "integration" TIMEOUT 900)
endif()

include(PlumbPackaging)

message(STATUS "plumb backends: aravis=${PLUMB_WITH_ARAVIS} libcamera=${PLUMB_WITH_LIBCAMERA} "
               "v4l2=${PLUMB_WITH_V4L2} systemd=${PLUMB_WITH_SYSTEMD}")
