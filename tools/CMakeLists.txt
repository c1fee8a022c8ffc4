# SPDX-License-Identifier: Apache-2.0
# tools/: the `plumb` CLI (thin wiring over the libraries; one plumb_<command>.cc per command),
# scripts and the Python client example.
file(GLOB _plumb_cli CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/plumb_*.cc
     ${CMAKE_CURRENT_SOURCE_DIR}/cli*.cc)
list(FILTER _plumb_cli EXCLUDE REGEX "_(test|benchmark)\\.cc$")
add_executable(plumb ${_plumb_cli})
target_include_directories(plumb PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(plumb PRIVATE plumb_solver plumb_capture_backends opencv_imgcodecs
                      yaml-cpp nlohmann_json::nlohmann_json CLI11::CLI11)
if(TARGET plumb_daemon)
  target_link_libraries(plumb PRIVATE plumb_daemon)
endif()
plumb_target_warnings(plumb)
install(TARGETS plumb RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# `plumb report` runs the Python report generator tools/report/plumb_report (matplotlib): from
# the source tree in a build, from share/plumb/python when installed.
target_compile_definitions(
  plumb PRIVATE PLUMB_REPORT_PYTHON="${PLUMB_PYTHON}"
                PLUMB_REPORT_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/report")
install(DIRECTORY report/plumb_report DESTINATION ${CMAKE_INSTALL_DATADIR}/plumb/python
        FILES_MATCHING PATTERN "*.py")
