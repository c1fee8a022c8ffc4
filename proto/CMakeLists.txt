# SPDX-License-Identifier: Apache-2.0
# plumb_proto: LCM message types (package plumb), generated to C++ headers and to Python at build
# time with lcm-gen. Header-only INTERFACE library; depends on nothing else of plumb.
file(GLOB PLUMB_LCM_TYPES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.lcm)
set(PLUMB_LCM_CPP_DIR ${CMAKE_CURRENT_BINARY_DIR}/cpp)
set(PLUMB_LCM_PY_DIR ${CMAKE_CURRENT_BINARY_DIR}/python CACHE INTERNAL "generated Python types")
set(_outputs)
foreach(lcm ${PLUMB_LCM_TYPES})
  get_filename_component(type ${lcm} NAME_WE)
  list(APPEND _outputs ${PLUMB_LCM_CPP_DIR}/plumb/${type}.hpp ${PLUMB_LCM_PY_DIR}/plumb/${type}.py)
endforeach()
add_custom_command(
  OUTPUT ${_outputs}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${PLUMB_LCM_CPP_DIR} ${PLUMB_LCM_PY_DIR}
  COMMAND ${LCM_GEN_EXECUTABLE} -x --cpp-hpath ${PLUMB_LCM_CPP_DIR} ${PLUMB_LCM_TYPES}
  COMMAND ${LCM_GEN_EXECUTABLE} -p --ppath ${PLUMB_LCM_PY_DIR} ${PLUMB_LCM_TYPES}
  DEPENDS ${PLUMB_LCM_TYPES}
  COMMENT "lcm-gen: C++ and Python types of package plumb"
  VERBATIM)
add_custom_target(plumb_proto_gen DEPENDS ${_outputs})

add_library(plumb_proto INTERFACE)
add_library(plumb::plumb_proto ALIAS plumb_proto)
add_dependencies(plumb_proto plumb_proto_gen)
target_include_directories(plumb_proto SYSTEM INTERFACE
  $<BUILD_INTERFACE:${PLUMB_LCM_CPP_DIR}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/plumb/proto>)
target_link_libraries(plumb_proto INTERFACE PkgConfig::LCM)
install(TARGETS plumb_proto EXPORT plumbTargets)
install(DIRECTORY ${PLUMB_LCM_CPP_DIR}/plumb DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/plumb/proto)
install(FILES ${PLUMB_LCM_TYPES} DESTINATION ${CMAKE_INSTALL_DATADIR}/plumb/lcm)

if(PLUMB_BUILD_TESTS)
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
endif()
