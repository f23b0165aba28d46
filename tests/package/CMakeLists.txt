# tests/package: the board configuration parses, and cpack -G DEB builds a
# package with the right files, modes, architecture, dependencies and a unit
# that systemd-analyze verifies (check_deb.sh). Runs in every build: the host
# build checks the amd64 package, the cross builds their arm64 / armhf one.
add_executable(qfusion_config_check config_check.cpp)
target_link_libraries(qfusion_config_check PRIVATE qfusion::daemon_config qfusion::warnings)

# The packaged /etc/qfusion/qfusiond.toml, straight from the source tree
# (under qemu in cross builds: COMMAND names a target).
add_test(NAME package_board_config
         COMMAND qfusion_config_check ${PROJECT_SOURCE_DIR}/platform/packaging/qfusiond.toml --board)
set_tests_properties(package_board_config PROPERTIES LABELS "package;unit")
# The check must be able to fail: the development example is not a board config.
add_test(NAME package_board_config_rejects_example
         COMMAND qfusion_config_check ${PROJECT_SOURCE_DIR}/platform/examples/qfusiond.toml --board)
set_tests_properties(package_board_config_rejects_example PROPERTIES LABELS "package;unit" WILL_FAIL TRUE)

find_program(QFUSION_DPKG_DEB dpkg-deb)
find_program(QFUSION_READELF NAMES readelf)
if(NOT TARGET qfusiond OR NOT QFUSION_DPKG_DEB OR NOT QFUSION_READELF)
  message(STATUS "tests/package: the .deb test needs qfusiond, dpkg-deb and readelf")
  return()
endif()

if(DEFINED QFUSION_DEB_ARCH)
  set(_arch ${QFUSION_DEB_ARCH})
else()
  execute_process(COMMAND dpkg --print-architecture OUTPUT_VARIABLE _arch OUTPUT_STRIP_TRAILING_WHITESPACE)
endif()
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64)$")
  set(_machine "AArch64")
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^arm")
  set(_machine "ARM")
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64)$")
  set(_machine "Advanced Micro Devices X86-64")
else()
  set(_machine "${CMAKE_SYSTEM_PROCESSOR}")
endif()
string(REPLACE ";" "|" _emu "${CMAKE_CROSSCOMPILING_EMULATOR}")

add_test(NAME package_deb
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_deb.sh
                 --build ${PROJECT_BINARY_DIR}
                 --work ${CMAKE_CURRENT_BINARY_DIR}/deb
                 --arch ${_arch}
                 --machine "${_machine}"
                 --multiarch "${CMAKE_LIBRARY_ARCHITECTURE}"
                 --version ${PROJECT_VERSION}
                 --emulator "${_emu}"
                 --config-check $<TARGET_FILE:qfusion_config_check>)
# cpack installs the whole build: nothing else may build or package meanwhile.
set_tests_properties(package_deb PROPERTIES LABELS "package;integration" RUN_SERIAL TRUE TIMEOUT 300
                                 SKIP_RETURN_CODE 77)
