# SPDX-License-Identifier: Apache-2.0
# plumb_proto: LCM message types (package plumb), generated to C++ headers and to Python at build
# time with lcm-gen. Header-only INTERFACE library; depends on nothing else of plumb.
# proto/released/<release>/ holds each release's .lcm files as they were released: the freeze
# test compares their fingerprints with the current types', and the release clients (what a
# client built from that release sees) are generated from them (proto/README.md).

# plumb_lcm_generate(TARGET name TYPES a.lcm ... CPP_DIR dir [PY_DIR dir] [PACKAGE_PREFIX p])
# Runs lcm-gen on TYPES into CPP_DIR (headers <p>/plumb/<type>.hpp, or plumb/<type>.hpp without
# a prefix) and PY_DIR (package plumb); TARGET depends on every generated file.
function(plumb_lcm_generate)
  cmake_parse_arguments(ARG "" "TARGET;CPP_DIR;PY_DIR;PACKAGE_PREFIX" "TYPES" ${ARGN})
  set(package_dir plumb)
  set(prefix_args)
  if(ARG_PACKAGE_PREFIX)
    set(package_dir ${ARG_PACKAGE_PREFIX}/plumb)
    set(prefix_args --package-prefix ${ARG_PACKAGE_PREFIX})
  endif()
  set(outputs)
  set(commands COMMAND ${CMAKE_COMMAND} -E make_directory ${ARG_CPP_DIR}
               COMMAND ${LCM_GEN_EXECUTABLE} -x ${prefix_args} --cpp-hpath ${ARG_CPP_DIR}
                       ${ARG_TYPES})
  if(ARG_PY_DIR)
    list(APPEND commands COMMAND ${CMAKE_COMMAND} -E make_directory ${ARG_PY_DIR}
                         COMMAND ${LCM_GEN_EXECUTABLE} -p ${prefix_args} --ppath ${ARG_PY_DIR}
                                 ${ARG_TYPES})
  endif()
  foreach(lcm ${ARG_TYPES})
    get_filename_component(type ${lcm} NAME_WE)
    list(APPEND outputs ${ARG_CPP_DIR}/${package_dir}/${type}.hpp)
    if(ARG_PY_DIR)
      list(APPEND outputs ${ARG_PY_DIR}/plumb/${type}.py)
    endif()
  endforeach()
  add_custom_command(OUTPUT ${outputs} ${commands} DEPENDS ${ARG_TYPES}
                     COMMENT "lcm-gen: ${ARG_TARGET}" VERBATIM)
  add_custom_target(${ARG_TARGET} DEPENDS ${outputs})
endfunction()

file(GLOB PLUMB_LCM_TYPES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.lcm)
set(PLUMB_LCM_CPP_DIR ${CMAKE_CURRENT_BINARY_DIR}/cpp)
set(PLUMB_LCM_PY_DIR ${CMAKE_CURRENT_BINARY_DIR}/python CACHE INTERNAL "generated Python types")
plumb_lcm_generate(TARGET plumb_proto_gen TYPES ${PLUMB_LCM_TYPES}
                   CPP_DIR ${PLUMB_LCM_CPP_DIR} PY_DIR ${PLUMB_LCM_PY_DIR})

add_library(plumb_proto INTERFACE)
add_library(plumb::plumb_proto ALIAS plumb_proto)
add_dependencies(plumb_proto plumb_proto_gen)
target_include_directories(plumb_proto SYSTEM INTERFACE
  $<BUILD_INTERFACE:${PLUMB_LCM_CPP_DIR}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/plumb/proto>)
target_link_libraries(plumb_proto INTERFACE PkgConfig::LCM)
install(TARGETS plumb_proto EXPORT plumbTargets)
install(DIRECTORY ${PLUMB_LCM_CPP_DIR}/plumb DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/plumb/proto)
install(FILES ${PLUMB_LCM_TYPES} DESTINATION ${CMAKE_INSTALL_DATADIR}/plumb/lcm)

if(NOT PLUMB_BUILD_TESTS)
  return()
endif()

plumb_add_gtest(SOURCE proto_roundtrip_test.cc LINK plumb_proto)
add_executable(proto_write_samples proto_write_samples_main.cc)
target_link_libraries(proto_write_samples PRIVATE plumb_proto)
plumb_target_warnings(proto_write_samples)
if(PLUMB_HAVE_PYTHON)
  add_test(NAME proto_python_decodes_cpp_bytes
           COMMAND ${PLUMB_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/proto_roundtrip_test.py
                   --writer $<TARGET_FILE:proto_write_samples> --types ${PLUMB_LCM_PY_DIR}
                   --workdir ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(proto_python_decodes_cpp_bytes PROPERTIES LABELS "unit")
endif()

# Each release's types, twice: as that release's clients generated them (plumb/<type>.hpp and
# Python package plumb, for the release clients), and under the package prefix
# plumb_release<release> so that the freeze test sees every release and the current types in
# one program. A release folder is all it takes; the list of types of the freeze test is
# generated here.
set(_registry_includes "")
set(_registry_released "")
set(_registry_current "")
foreach(lcm ${PLUMB_LCM_TYPES})
  get_filename_component(type ${lcm} NAME_WE)
  string(APPEND _registry_includes "#include \"plumb/${type}.hpp\"\n")
  string(APPEND _registry_current
         "    {\"\", \"${type}\", \"${lcm}\", &::plumb::${type}::getHash},\n")
endforeach()
file(GLOB _releases LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}/released
     CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/released/*)
set(_lcm_releases "")
foreach(release ${_releases})
  set(dir ${CMAKE_CURRENT_SOURCE_DIR}/released/${release})
  if(NOT IS_DIRECTORY ${dir})
    continue()
  endif()
  if(NOT release MATCHES "^[0-9]+$")
    message(FATAL_ERROR "proto/released/${release}: release folders are named by number")
  endif()
  list(APPEND _lcm_releases ${release})
  file(GLOB types CONFIGURE_DEPENDS ${dir}/*.lcm)
  set(out ${CMAKE_CURRENT_BINARY_DIR}/released/${release})
  plumb_lcm_generate(TARGET plumb_proto_release${release}_gen TYPES ${types}
                     CPP_DIR ${out}/cpp PY_DIR ${out}/python)
  plumb_lcm_generate(TARGET plumb_proto_release${release}_prefixed_gen TYPES ${types}
                     CPP_DIR ${out}/prefixed PACKAGE_PREFIX plumb_release${release})
  foreach(lcm ${types})
    get_filename_component(type ${lcm} NAME_WE)
    string(APPEND _registry_includes "#include \"plumb_release${release}/plumb/${type}.hpp\"\n")
    string(APPEND _registry_released "    {\"${release}\", \"${type}\", \"${lcm}\", "
                                     "&::plumb_release${release}::plumb::${type}::getHash},\n")
  endforeach()
endforeach()

set(_registry ${CMAKE_CURRENT_BINARY_DIR}/registry/lcm_type_registry.h)
file(CONFIGURE OUTPUT ${_registry} CONTENT
"// SPDX-License-Identifier: Apache-2.0
// Generated by proto/CMakeLists.txt: every current and released LCM type with its fingerprint.
#pragma once

#include <cstdint>

${_registry_includes}
namespace plumb::lcm_registry {

struct LcmType {
  const char* release;  // \"\" for the current types of proto/.
  const char* name;     // The struct's name, e.g. status_t.
  const char* lcm_file;
  int64_t (*fingerprint)();
};

inline constexpr char kFingerprintTable[] = \"${CMAKE_CURRENT_SOURCE_DIR}/released/fingerprints.txt\";
inline const LcmType kCurrentTypes[] = {
${_registry_current}};
inline const LcmType kReleasedTypes[] = {
${_registry_released}};

}  // namespace plumb::lcm_registry
")
plumb_add_gtest(SOURCE lcm_freeze_test.cc LINK plumb_proto)
target_include_directories(lcm_freeze_test PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/registry)
foreach(release ${_lcm_releases})
  target_include_directories(lcm_freeze_test SYSTEM PRIVATE
                             ${CMAKE_CURRENT_BINARY_DIR}/released/${release}/prefixed)
  add_dependencies(lcm_freeze_test plumb_proto_release${release}_prefixed_gen)
endforeach()

# The release clients: release_client_<release> is built from that release's headers only (as a
# client of that release was), release_client_current from today's; tests/lcm_release_clients_test
# runs them (and release_client.py on each release's Python types) against plumbd.
foreach(release ${_lcm_releases} current)
  set(client release_client_${release})
  add_executable(${client} release_client_main.cc)
  target_link_libraries(${client} PRIVATE PkgConfig::LCM)
  plumb_target_warnings(${client})
  if(release STREQUAL "current")
    target_link_libraries(${client} PRIVATE plumb_proto)
    target_compile_definitions(${client} PRIVATE PLUMB_CLIENT_STATUS_V2=1)
  else()
    target_include_directories(${client} SYSTEM PRIVATE
                               ${CMAKE_CURRENT_BINARY_DIR}/released/${release}/cpp)
    add_dependencies(${client} plumb_proto_release${release}_gen)
  endif()
endforeach()
