# SPDX-License-Identifier: Apache-2.0
# libFuzzer targets (PLUMB_BUILD_FUZZERS, clang, ASan + UBSan): one executable per
# <target>_fuzzer.cc, its seed corpus in corpus/<target>/. tools/fuzz.sh builds `plumb_fuzzers`
# and runs them; a new target is one more <target>_fuzzer.cc and corpus folder, nothing else.
file(GLOB _fuzzers CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_fuzzer.cc)
set(_fuzz_libs plumb_solver plumb_capture_backends plumb_proto)
if(TARGET plumb_daemon)
  list(APPEND _fuzz_libs plumb_daemon)
endif()
add_custom_target(plumb_fuzzers)
set(_names)
foreach(f ${_fuzzers})
  get_filename_component(name ${f} NAME_WE)
  add_executable(${name} ${f})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${_fuzz_libs})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  plumb_target_warnings(${name})
  add_dependencies(plumb_fuzzers ${name})
  string(REGEX REPLACE "_fuzzer$" "" target ${name})
  list(APPEND _names ${target})
endforeach()
# The list tools/fuzz.sh runs (one target per line).
list(JOIN _names "\n" _lines)
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/fuzz_targets.txt CONTENT "${_lines}\n")

# Writes the LCM seeds (encoded proto samples and near-valid variants) into corpus/lcm_*/.
add_executable(write_lcm_seeds write_lcm_seeds_main.cc)
target_include_directories(write_lcm_seeds PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/proto)
target_link_libraries(write_lcm_seeds PRIVATE plumb_proto)
plumb_target_warnings(write_lcm_seeds)
add_dependencies(plumb_fuzzers write_lcm_seeds)
if(PLUMB_BUILD_TESTS)
  # The committed LCM seeds are what the writer makes today (a changed .lcm changes the
  # fingerprint, and stale seeds would only exercise the fingerprint check).
  add_test(NAME fuzz_lcm_seeds_current
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_lcm_seeds.sh $<TARGET_FILE:write_lcm_seeds>
                   ${CMAKE_CURRENT_SOURCE_DIR}/corpus)
  set_tests_properties(fuzz_lcm_seeds_current PROPERTIES LABELS "unit")
endif()
