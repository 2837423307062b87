# Install rules (`cmake --install BUILD [--prefix /usr]`), by target name so
# that they hold wherever a target is defined; included at the end of the
# top-level CMakeLists.txt. scripts/package.sh packs exactly what this
# installs into the Debian package (docs/bench-setup.md, "The package").
#
#   bin/                 wood3dd, wood3d
#   share/wood3d/        the example configs (sim.toml, bench-*.toml), console/ (if present)
#   share/doc/wood3d/    README.md, LICENSE, docs/*.md
#   SYSTEMD_UNITDIR      wood3dd.service, configured with the installed paths
#   UDEV_RULESDIR        60-wood3d-gpio.rules (/dev/gpiochip* to the group gpio)
#   etc/wood3d/          wood3dd.toml, the default configuration (the package's conffile)
include(GNUInstallDirs)

# A pkg-config variable without the cross build's sysroot in front (pkgconf
# prefixes it), or FALLBACK when the module is not there.
function(wood3d_pkg_dir out module variable fallback)
  set(dir "")
  if(PKG_CONFIG_FOUND)
    pkg_get_variable(dir ${module} ${variable})
  endif()
  if(dir AND CMAKE_SYSROOT)
    string(FIND "${dir}" "${CMAKE_SYSROOT}" at)
    if(at EQUAL 0)
      string(LENGTH "${CMAKE_SYSROOT}" n)
      string(SUBSTRING "${dir}" ${n} -1 dir)
    endif()
  endif()
  if(NOT dir)
    set(dir "${fallback}")
  endif()
  set(${out} "${dir}" PARENT_SCOPE)
endfunction()

wood3d_pkg_dir(unitdir systemd systemdsystemunitdir "lib/systemd/system")
wood3d_pkg_dir(udevdir udev udevdir "lib/udev")
set(WOOD3D_SYSTEMD_UNITDIR "${unitdir}" CACHE STRING "where the systemd unit is installed (pkg-config systemd)")
set(WOOD3D_UDEV_RULESDIR "${udevdir}/rules.d" CACHE STRING "where the udev rule is installed (pkg-config udev)")

# The paths the unit names. The state directory is systemd's StateDirectory=
# (always /var/lib/<name>), not the prefix's.
set(WOOD3D_CONFIG_FILE "${CMAKE_INSTALL_FULL_SYSCONFDIR}/wood3d/wood3dd.toml")
set(WOOD3D_STATE_DIR "/var/lib/wood3d")
configure_file(${PROJECT_SOURCE_DIR}/config/wood3dd.service.in ${PROJECT_BINARY_DIR}/config/wood3dd.service @ONLY)

# The default configuration: the simulated station, idle (no session at
# launch), so that a started service harms nothing on a machine without a
# bench; generated from sim.toml so that both say the same.
file(READ ${PROJECT_SOURCE_DIR}/config/sim.toml sim_toml)
string(REPLACE "open_at_launch = true " "open_at_launch = false" default_toml "${sim_toml}")
if(default_toml STREQUAL sim_toml)
  message(FATAL_ERROR "config/sim.toml: no 'open_at_launch = true ' line to turn off for the default configuration")
endif()
file(READ ${PROJECT_SOURCE_DIR}/packaging/wood3dd.toml.head head)
file(WRITE ${PROJECT_BINARY_DIR}/config/wood3dd.toml "${head}${default_toml}")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/config/sim.toml ${PROJECT_SOURCE_DIR}/packaging/wood3dd.toml.head)

install(TARGETS wood3dd wood3d RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES config/sim.toml config/bench-libcamera.toml config/bench-uvc.toml
  DESTINATION ${CMAKE_INSTALL_DATADIR}/wood3d)
if(EXISTS ${PROJECT_SOURCE_DIR}/console)
  # The operator console's web files, served as they are (no build step).
  install(DIRECTORY console/ DESTINATION ${CMAKE_INSTALL_DATADIR}/wood3d/console
    PATTERN node_modules EXCLUDE PATTERN "*test*" EXCLUDE PATTERN "package*.json" EXCLUDE)
  # three.js, the one module the page loads from npm (served as
  # /vendor/three.module.js; scripts/install-deps.sh runs npm ci).
  install(FILES console/node_modules/three/build/three.module.js
    DESTINATION ${CMAKE_INSTALL_DATADIR}/wood3d/console/node_modules/three/build)
  install(FILES console/node_modules/three/LICENSE DESTINATION ${CMAKE_INSTALL_DATADIR}/wood3d/console/node_modules/three)
endif()
install(FILES ${PROJECT_BINARY_DIR}/config/wood3dd.service DESTINATION ${WOOD3D_SYSTEMD_UNITDIR})
install(FILES packaging/60-wood3d-gpio.rules DESTINATION ${WOOD3D_UDEV_RULESDIR})
# An absolute destination: /etc, not /usr/etc, for the prefix /usr (GNUInstallDirs).
install(FILES ${PROJECT_BINARY_DIR}/config/wood3dd.toml DESTINATION ${CMAKE_INSTALL_FULL_SYSCONFDIR}/wood3d)
file(GLOB doc_pages ${PROJECT_SOURCE_DIR}/docs/*.md)
install(FILES README.md ${doc_pages} DESTINATION ${CMAKE_INSTALL_DOCDIR})
# Debian's copyright file (machine-readable format, the licence text from
# LICENSE: the AGPL is not in /usr/share/common-licenses) and changelog
# (scripts/package.sh writes changelog.gz).
file(READ ${PROJECT_SOURCE_DIR}/packaging/copyright.head copyright)
file(READ ${PROJECT_SOURCE_DIR}/LICENSE licence)
string(REGEX REPLACE "[ \t]+\n" "\n" licence "${licence}")
string(STRIP "${licence}" licence)
string(REPLACE "\n\n" "\n.\n" licence "${licence}")
string(REPLACE "\n\n" "\n.\n" licence "${licence}")  # a second blank line in a row
string(REPLACE "\n" "\n " licence "${licence}")
string(APPEND copyright " ${licence}\n")
file(WRITE ${PROJECT_BINARY_DIR}/packaging/copyright "${copyright}")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/LICENSE ${PROJECT_SOURCE_DIR}/packaging/copyright.head)
install(FILES ${PROJECT_BINARY_DIR}/packaging/copyright DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(FILES ${PROJECT_BINARY_DIR}/packaging/changelog.gz DESTINATION ${CMAKE_INSTALL_DOCDIR} OPTIONAL)
# The manual pages, gzipped as Debian wants them (-n: no name or time inside).
foreach(page wood3d.1 wood3dd.1)
  execute_process(COMMAND gzip -9n -c ${PROJECT_SOURCE_DIR}/packaging/man/${page}
    OUTPUT_FILE ${PROJECT_BINARY_DIR}/packaging/${page}.gz RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "gzip of packaging/man/${page} failed")
  endif()
  install(FILES ${PROJECT_BINARY_DIR}/packaging/${page}.gz DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/packaging/man/${page})
endforeach()
