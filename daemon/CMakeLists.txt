# SPDX-License-Identifier: Apache-2.0
# plumb_daemon and plumbd: configuration, state machine, LCM in/out, persistence, systemd notify.
# May use everything below it (solver, capture, proto).
file(GLOB _daemon_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
list(FILTER _daemon_sources EXCLUDE REGEX "_(test|benchmark|main)\\.cc$")
if(NOT _daemon_sources)
  return()
endif()
plumb_add_folder_library(
  NAME plumb_daemon
  DIRS .
  LINK_PUBLIC plumb_solver plumb_capture_backends plumb_proto yaml-cpp nlohmann_json::nlohmann_json)
if(PLUMB_WITH_SYSTEMD)
  target_link_libraries(plumb_daemon PRIVATE PkgConfig::SYSTEMD)
  target_compile_definitions(plumb_daemon PRIVATE PLUMB_WITH_SYSTEMD=1)
endif()
install(TARGETS plumb_daemon EXPORT plumbTargets)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/plumbd_main.cc)
  add_executable(plumbd plumbd_main.cc)
  target_link_libraries(plumbd PRIVATE plumb_daemon)
  plumb_target_warnings(plumbd)
  install(TARGETS plumbd RUNTIME DESTINATION ${CMAKE_INSTALL_SBINDIR})
endif()
