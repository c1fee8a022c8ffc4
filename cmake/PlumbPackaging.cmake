# SPDX-License-Identifier: Apache-2.0
# The Debian package (CPack, DEB): `cmake --build build --target package` makes
# plumb_<version>_<arch>.deb of the install component `runtime`: plumbd, plumb, the systemd unit
# and /etc/plumb/plumbd.yaml (a conffile); the maintainer scripts of cmake/debian/ make the system
# user plumb and /var/lib/plumb and enable the unit. Depends are computed by dpkg-shlibdeps.
# The package test (tests/package/deb_install_test.sh) installs it with dpkg into a scratch root.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME plumb)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_VENDOR "plumb")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "camera-network calibration from a swinging bead string")
set(CPACK_DEBIAN_PACKAGE_DESCRIPTION
    "plumbd grabs synchronized frames from every camera of a capture room (V4L2, libcamera,\n"
    "GigE Vision through Aravis, recordings), tracks a string of beads swinging from one\n"
    "point of the ceiling, calibrates each camera by Zhang's one-dimensional-object method and\n"
    "the network in a joint bundle adjustment, and publishes intrinsics and poses over LCM.\n"
    "plumb is the command-line tool for offline work (simulate, track, solve, export, ctl).")
string(REPLACE ";" "" CPACK_DEBIAN_PACKAGE_DESCRIPTION "${CPACK_DEBIAN_PACKAGE_DESCRIPTION}")
set(CPACK_DEBIAN_PACKAGE_MAINTAINER "plumb developers <plumb-dev@localhost>")
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
# Shared-library dependencies from dpkg-shlibdeps; passwd for the postinst's useradd.
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "passwd")
# `plumb report` (and the report plumbd writes after each solve) runs a Python generator.
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "systemd, python3, python3-matplotlib, python3-numpy, python3-yaml")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    ${PROJECT_SOURCE_DIR}/cmake/debian/conffiles ${PROJECT_SOURCE_DIR}/cmake/debian/postinst
    ${PROJECT_SOURCE_DIR}/cmake/debian/prerm ${PROJECT_SOURCE_DIR}/cmake/debian/postrm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION TRUE)
set(CPACK_STRIP_FILES TRUE)
# Only the runtime component, installed under /usr with DESTDIR (the unit and /etc are placed by
# cmake/PlumbInstallService.cmake for that prefix).
set(CPACK_SET_DESTDIR ON)
set(CPACK_INSTALL_PREFIX /usr)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_INSTALL_CMAKE_PROJECTS "${PROJECT_BINARY_DIR};${PROJECT_NAME};runtime;/")
set(CPACK_OUTPUT_FILE_PREFIX ${PROJECT_BINARY_DIR}/packages)
include(CPack)

if(PLUMB_BUILD_TESTS AND TARGET plumbd)
  add_test(NAME deb_package_install
           COMMAND ${PROJECT_SOURCE_DIR}/tests/package/deb_install_test.sh
                   ${PROJECT_BINARY_DIR}/CPackConfig.cmake)
  set_tests_properties(deb_package_install PROPERTIES LABELS "integration" SKIP_RETURN_CODE 77
                       TIMEOUT 600 RESOURCE_LOCK plumb_package)
endif()
