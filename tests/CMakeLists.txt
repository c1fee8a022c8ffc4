# SPDX-License-Identifier: Apache-2.0
# End-to-end and integration tests (they may use every library), shared test helpers, and
# benchmarks that span folders. Unit tests sit beside their code.
file(GLOB _helpers CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/helpers/*.cc)
set(_all_libs plumb_solver plumb_capture_backends plumb_proto opencv_imgcodecs opencv_calib3d
    yaml-cpp nlohmann_json::nlohmann_json)
if(TARGET plumb_daemon)
  list(APPEND _all_libs plumb_daemon)
endif()
if(_helpers)
  add_library(plumb_test_helpers ${_helpers})
  target_link_libraries(plumb_test_helpers PUBLIC ${_all_libs} GTest::gtest)
  target_include_directories(plumb_test_helpers PUBLIC ${PROJECT_SOURCE_DIR})
  plumb_target_warnings(plumb_test_helpers)
  list(APPEND _all_libs plumb_test_helpers)
endif()
file(GLOB _tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
foreach(t ${_tests})
  plumb_add_gtest(SOURCE ${t} LINK ${_all_libs} LABELS integration TIMEOUT 600)
endforeach()
file(GLOB _benchmarks CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/benchmarks/*_benchmark.cc)
foreach(b ${_benchmarks})
  plumb_add_benchmark(SOURCE ${b} LINK ${_all_libs})
endforeach()

# `plumb report` end to end (simulate -> solve -> report, the page checked and opened in headless
# Chromium); skipped (77) only when chromium is absent.
if(PLUMB_HAVE_PYTHON)
  add_test(NAME report_test
           COMMAND ${PLUMB_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/report_test.py --plumb
                   $<TARGET_FILE:plumb> --workdir ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(report_test PROPERTIES LABELS integration SKIP_RETURN_CODE 77 TIMEOUT 300)
endif()

# Crash safety (issue 13), short: plumbd SIGKILLed 5 times at random points of collection,
# solving and publishing; fails when an observation persisted before a kill is missing after it
# or a state file does not parse. `tools/kill_test.sh --kills 50` is the full series.
if(PLUMB_HAVE_PYTHON)
  add_test(NAME kill_test
           COMMAND ${PROJECT_SOURCE_DIR}/tools/kill_test.sh --build ${PROJECT_BINARY_DIR} --kills 5
                   --seed 3 --work ${CMAKE_CURRENT_BINARY_DIR}/kill-test)
  set_tests_properties(kill_test PROPERTIES LABELS integration TIMEOUT 300)
endif()
