# SPDX-License-Identifier: Apache-2.0
# Finds every third-party dependency as an imported target (Debian 12 packages).

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Ceres 2.1 REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio calib3d)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fmt 9 REQUIRED)
find_package(CLI11 2 REQUIRED)  # Header-only: the command lines of plumb and plumbd.
# Boost.Math (header-only): the normal and chi-square quantiles of solver/math/statistics.cc.
find_package(Boost 1.74 REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)

# LCM: Debian ships lcm.pc only (no CMake config, no lcmUtilities.cmake).
pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm)
find_program(LCM_GEN_EXECUTABLE lcm-gen REQUIRED)

# Optional hardware backends and service integration: ON when found.
pkg_check_modules(ARAVIS QUIET IMPORTED_TARGET aravis-0.8)
pkg_check_modules(LIBCAMERA QUIET IMPORTED_TARGET libcamera)
pkg_check_modules(LIBV4L2 QUIET IMPORTED_TARGET libv4l2)
pkg_check_modules(SYSTEMD QUIET IMPORTED_TARGET libsystemd)
option(PLUMB_WITH_ARAVIS "GigE Vision / USB3 Vision backend (Aravis)" ${ARAVIS_FOUND})
option(PLUMB_WITH_LIBCAMERA "libcamera backend" ${LIBCAMERA_FOUND})
option(PLUMB_WITH_V4L2 "V4L2 backend (libv4l2 for format conversion)" ${LIBV4L2_FOUND})
option(PLUMB_WITH_SYSTEMD "sd_notify through libsystemd (else the protocol is spoken directly)"
       ${SYSTEMD_FOUND})
foreach(dep ARAVIS LIBCAMERA LIBV4L2 SYSTEMD)
  set(_opt ${dep})
  if(dep STREQUAL "LIBV4L2")
    set(_opt V4L2)
  endif()
  if(PLUMB_WITH_${_opt} AND NOT ${dep}_FOUND)
    message(FATAL_ERROR "PLUMB_WITH_${_opt}=ON but its library was not found by pkg-config")
  endif()
endforeach()

if(PLUMB_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()
if(PLUMB_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

# Python (project-local venv made by tools/setup.sh) for LCM clients and cross-language tests.
set(PLUMB_PYTHON "${PROJECT_SOURCE_DIR}/.venv/bin/python" CACHE FILEPATH
    "Python interpreter with the PyPI lcm, numpy and PyYAML packages")
if(EXISTS "${PLUMB_PYTHON}")
  set(PLUMB_HAVE_PYTHON ON)
else()
  set(PLUMB_HAVE_PYTHON OFF)
  message(WARNING "No Python venv at ${PLUMB_PYTHON}: run tools/setup.sh; Python tests disabled")
endif()
