# SPDX-License-Identifier: Apache-2.0
# Install-time part of daemon/CMakeLists.txt: the systemd unit for the prefix of this install and
# the default configuration in its etc (GNUInstallDirs' rule: /etc for the prefixes / and /usr,
# else <prefix>/etc). Variables set just before by install(CODE): PLUMB_UNIT_TEMPLATE,
# PLUMB_UNIT_STAGING, PLUMB_CONFIG_FILE, PLUMB_SBINDIR, PLUMB_SYSCONFDIR, PLUMB_UNIT_DIR.
function(_plumb_full_path dir out)
  if(IS_ABSOLUTE "${dir}")
    set(full "${dir}")
  else()
    set(full "${CMAKE_INSTALL_PREFIX}/${dir}")
  endif()
  string(REGEX REPLACE "/+" "/" full "${full}")
  set(${out} "${full}" PARENT_SCOPE)
endfunction()

if(IS_ABSOLUTE "${PLUMB_SYSCONFDIR}")
  set(_etc "${PLUMB_SYSCONFDIR}")
elseif(CMAKE_INSTALL_PREFIX MATCHES "^/(usr/?)?$")
  set(_etc "/${PLUMB_SYSCONFDIR}")
else()
  set(_etc "${CMAKE_INSTALL_PREFIX}/${PLUMB_SYSCONFDIR}")
endif()
_plumb_full_path("${_etc}" _etc)
_plumb_full_path("${PLUMB_SBINDIR}/plumbd" PLUMBD_BINARY)
set(PLUMBD_CONFIG "${_etc}/plumb/plumbd.yaml")
configure_file("${PLUMB_UNIT_TEMPLATE}" "${PLUMB_UNIT_STAGING}" @ONLY)
_plumb_full_path("${PLUMB_UNIT_DIR}" _unit_dir)
file(INSTALL DESTINATION "${_unit_dir}" TYPE FILE FILES "${PLUMB_UNIT_STAGING}")
file(INSTALL DESTINATION "${_etc}/plumb" TYPE FILE FILES "${PLUMB_CONFIG_FILE}")
