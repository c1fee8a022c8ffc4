# SPDX-License-Identifier: Apache-2.0
# The install test: `cmake --install` of the component `dev` into a scratch prefix, then checks
# that exactly the listed public headers were installed (no internal header, no test helper),
# that each includes installed headers only, and builds and runs tests/install/consumer against
# the prefix (find_package(plumb), every installed header in one translation unit).
# cmake -DBUILD=<plumb build> -DWORK=<scratch> -DCONSUMER=<consumer source>
#       -DPUBLIC_HEADERS=<list file> -DGENERATOR=... -DCXX=... -DC=... -P install_consumer_test.cmake
foreach(var BUILD WORK CONSUMER PUBLIC_HEADERS GENERATOR CXX C)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "install_consumer_test.cmake: -D${var}= is required")
  endif()
endforeach()

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
  if(NOT rc EQUAL 0)
    string(REPLACE ";" " " cmd "${ARGN}")
    message(FATAL_ERROR "FAILED (${rc}): ${cmd}\n${out}")
  endif()
  message("${out}")
endfunction()

set(prefix ${WORK}/prefix)
file(REMOVE_RECURSE ${WORK})
run(${CMAKE_COMMAND} --install ${BUILD} --prefix ${prefix} --component dev)

# Exactly the public headers of the PUBLIC_HEADERS lists.
set(root ${prefix}/include/plumb)
file(STRINGS ${PUBLIC_HEADERS} expected)
list(SORT expected)
file(GLOB_RECURSE installed RELATIVE ${root} ${root}/*.h)
list(SORT installed)
set(extra ${installed})
list(REMOVE_ITEM extra ${expected})
set(missing ${expected})
list(REMOVE_ITEM missing ${installed})
if(extra OR missing)
  message(FATAL_ERROR "installed headers differ from the PUBLIC_HEADERS lists: installed but "
                      "not listed: ${extra}; listed but not installed: ${missing}")
endif()
list(LENGTH installed n)
message("${n} public headers installed, as listed")

# A public header includes installed headers only: an include of an internal header would not
# compile for a user (the consumer below would fail too, with a less direct message).
set(problems "")
foreach(h ${installed})
  file(STRINGS ${root}/${h} lines REGEX "^#include \"")
  foreach(line ${lines})
    string(REGEX REPLACE "^#include \"([^\"]+)\".*" "\\1" inc "${line}")
    if(NOT EXISTS ${root}/${inc} AND NOT EXISTS ${root}/proto/${inc})
      string(REGEX MATCH "^[^/]+" folder "${inc}")
      string(APPEND problems "\n  ${h} includes \"${inc}\", which is not installed: list it in "
                             "PUBLIC_HEADERS of ${folder}/CMakeLists.txt if it is API, or keep "
                             "it out of the public header")
    endif()
  endforeach()
endforeach()
if(problems)
  message(FATAL_ERROR "public headers include internal ones:${problems}")
endif()

# A consumer of the installed package.
set(consumer_build ${WORK}/consumer)
run(${CMAKE_COMMAND} -S ${CONSUMER} -B ${consumer_build} -G ${GENERATOR}
    -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=${CXX} -DCMAKE_C_COMPILER=${C}
    -DCMAKE_PREFIX_PATH=${prefix} -DPLUMB_INCLUDE_ROOT=${root})
run(${CMAKE_COMMAND} --build ${consumer_build} -j 1)
run(${consumer_build}/consumer)
file(REMOVE_RECURSE ${WORK})
