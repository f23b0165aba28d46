# Installation layout and the Debian package (issue 5; docs/deploy.md).
#
#   cmake --build build/host && (cd build/host && cpack -G DEB)
#     -> qfusion_<version>_amd64.deb   (cross builds: _arm64 / _armhf, the
#        architecture comes from the toolchain file's QFUSION_DEB_ARCH)
#
# Contents: the programs in /usr/bin, the board configuration
# /etc/qfusion/qfusiond.toml (a conffile), the DBC file, the docs, the
# hardened systemd unit, the sysusers.d entry for the user qfusion and the
# udev rule for /dev/gpiochip*. tests/package unpacks and checks the result.
include(GNUInstallDirs)

set(_pkg ${PROJECT_SOURCE_DIR}/platform/packaging)

# Programs (targets of other directories: install(TARGETS) allows that).
set(_programs qfusion-replay qfusion-sim qfusion-sim-record qfusion-monitor)  # monitor: where ncurses is found
if(TARGET qfusiond)
  list(PREPEND _programs qfusiond)
endif()
foreach(_t IN LISTS _programs)
  if(TARGET ${_t})
    install(TARGETS ${_t} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT qfusion)
  endif()
endforeach()

# Absolute destinations: these paths are fixed by systemd / Debian, not by
# the install prefix.
install(FILES ${_pkg}/qfusiond.toml DESTINATION /etc/qfusion
        PERMISSIONS OWNER_READ OWNER_WRITE GROUP_READ WORLD_READ COMPONENT qfusion)
install(FILES ${_pkg}/qfusiond.service DESTINATION /usr/lib/systemd/system COMPONENT qfusion)
install(FILES ${_pkg}/sysusers.conf DESTINATION /usr/lib/sysusers.d RENAME qfusion.conf COMPONENT qfusion)
install(FILES ${_pkg}/60-qfusion-gpio.rules DESTINATION /usr/lib/udev/rules.d COMPONENT qfusion)
install(FILES ${PROJECT_SOURCE_DIR}/platform/dbc/qfusion.dbc
        DESTINATION ${CMAKE_INSTALL_DATADIR}/qfusion COMPONENT qfusion)
install(FILES ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/docs/deploy.md
              ${PROJECT_SOURCE_DIR}/docs/linux-backend.md ${PROJECT_SOURCE_DIR}/docs/can-protocol.md
              ${PROJECT_SOURCE_DIR}/docs/method.md
        DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/qfusion COMPONENT qfusion)
install(FILES ${PROJECT_SOURCE_DIR}/platform/examples/qfusiond.toml
        DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/qfusion/examples COMPONENT qfusion)

# --- cpack -G DEB -------------------------------------------------------------
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME qfusion)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}")
set(CPACK_PACKAGE_CONTACT "qfusion maintainers <qfusion@localhost>")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES TRUE)
# Absolute destinations above are intended (Debian paths).
set(CPACK_WARN_ON_ABSOLUTE_INSTALL_DESTINATION OFF)

set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)  # qfusion_<version>_<arch>.deb
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_DESCRIPTION
    "${PROJECT_DESCRIPTION}\n qfusiond reads a classical accelerometer and an atom interferometer over\n SocketCAN with a GPIO trigger line, fuses them and transmits the result on\n CAN. Includes qfusion-replay (offline replay of recordings) and qfusion-sim.")
if(DEFINED QFUSION_DEB_ARCH)
  # Cross builds: dpkg --print-architecture would say amd64.
  set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE ${QFUSION_DEB_ARCH})
endif()
# Explicit, not dpkg-shlibdeps (which cannot resolve a cross build's
# libraries). tests/package checks that every DT_NEEDED library of the
# packaged programs belongs to a package named here.
set(CPACK_DEBIAN_PACKAGE_DEPENDS
    "libc6 (>= 2.34), libstdc++6 (>= 12), libgcc-s1 (>= 3.0), libgpiod2 (>= 1.6), libcap2 (>= 1:2.44), libtomlplusplus3 (>= 3.3.0)")
if(TARGET qfusion-monitor)
  string(APPEND CPACK_DEBIAN_PACKAGE_DEPENDS ", libncursesw6 (>= 6.4), libtinfo6 (>= 6.4)")
endif()
if(QFUSION_SANITIZE AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  # The asan preset's programs link GCC's shared sanitizer runtimes (a
  # package for debugging, not for boards).
  string(APPEND CPACK_DEBIAN_PACKAGE_DEPENDS ", libasan8, libubsan1")
endif()
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "can-utils, gpiod, systemd")
set(CPACK_DEBIAN_PACKAGE_SUGGESTS "python3-canmatrix")  # reads the DBC (Debian has no cantools)
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    ${_pkg}/debian/conffiles ${_pkg}/debian/postinst ${_pkg}/debian/prerm ${_pkg}/debian/postrm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION TRUE)

include(CPack)
