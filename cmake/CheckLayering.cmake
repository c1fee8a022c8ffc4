# SPDX-License-Identifier: Apache-2.0
# Fails when a folder includes a header of a folder it may not use (DESIGN.md's table):
#   solver  -> nothing of plumb but solver (and no LCM)
#   capture -> solver only (no daemon, tools, LCM)
#   daemon  -> solver, capture, proto (no tools)
# and inside solver/ the rooms of ARCHITECTURE.md (each may use the top of solver/):
#   tracker -> io/text_file.h;  zhang1d -> nothing;  network -> zhang1d, simulation (test helpers)
#   io, simulation -> no stage;  math -> nothing of plumb (every room may use it)
if(NOT ROOT)
  message(FATAL_ERROR "pass -DROOT=<source dir>")
endif()
set(rules
  "solver|capture/|daemon/|tools/|tests/|lcm/|plumb/[a-z_]+_t\\.hpp"
  "capture|daemon/|tools/|tests/|lcm/|plumb/[a-z_]+_t\\.hpp"
  "daemon|tools/|tests/"
  "solver/tracker|solver/zhang1d/|solver/network/|solver/simulation/|solver/calibrate\\.h"
  "solver/zhang1d|solver/network/|solver/tracker/|solver/io/|solver/simulation/|solver/calibrate\\.h"
  "solver/network|solver/tracker/|solver/io/|solver/calibrate\\.h"
  "solver/io|solver/tracker/|solver/zhang1d/|solver/network/|solver/simulation/|solver/calibrate\\.h"
  "solver/simulation|solver/tracker/|solver/zhang1d/|solver/network/|solver/io/|solver/calibrate\\.h"
  "solver/math|solver/[a-z_]+\\.h|solver/tracker/|solver/zhang1d/|solver/network/|solver/io/|solver/simulation/")
set(violations 0)
foreach(rule ${rules})
  string(REPLACE "|" ";" parts "${rule}")
  list(GET parts 0 folder)
  list(REMOVE_AT parts 0)
  string(REPLACE ";" "|" forbidden "${parts}")
  file(GLOB_RECURSE files ${ROOT}/${folder}/*.h ${ROOT}/${folder}/*.cc)
  foreach(f ${files})
    # Unit tests sit beside their code but may use test helpers from tests/.
    if(f MATCHES "_test\\.cc$" OR f MATCHES "_benchmark\\.cc$")
      continue()
    endif()
    file(STRINGS ${f} includes REGEX "^[ \t]*#[ \t]*include[ \t]*[<\"]")
    foreach(line ${includes})
      if(line MATCHES "[<\"](${forbidden})")
        message(SEND_ERROR "layering: ${f} may not include: ${line}")
        math(EXPR violations "${violations}+1")
      endif()
    endforeach()
  endforeach()
endforeach()
if(violations GREATER 0)
  message(FATAL_ERROR "${violations} layering violation(s); see ARCHITECTURE.md")
endif()
message(STATUS "layering OK")
