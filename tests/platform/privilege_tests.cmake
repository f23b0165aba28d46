# Least privilege: the write-path policy (unit), and the capability drop of
# qfusiond and of the privilege probe checked in /proc/PID/status, as root
# and as nobody through setpriv (docs/linux-backend.md, "Least privilege").
if(TARGET qfusion_linux)
  qfusion_add_test(privilege_unit_tests
    SOURCES ${CMAKE_CURRENT_LIST_DIR}/path_policy_test.cpp
    LIBS qfusion::linux
    LABELS "platform;privileges")
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(LIBCAP REQUIRED IMPORTED_TARGET libcap)
  target_link_libraries(privilege_unit_tests PRIVATE PkgConfig::LIBCAP)

  add_executable(privilege_probe ${CMAKE_CURRENT_LIST_DIR}/privilege_probe.cpp)
  target_link_libraries(privilege_probe PRIVATE qfusion::linux qfusion::warnings)
endif()

# Real processes and /proc: native presets only (under qemu-user it would
# test the emulator's capset / prctl, not the kernel's).
if(TARGET qfusiond AND TARGET privilege_probe AND NOT CMAKE_CROSSCOMPILING)
  add_test(NAME privilege_drop_test
           COMMAND bash ${CMAKE_CURRENT_LIST_DIR}/privilege_test.sh $<TARGET_FILE:qfusiond>
                   $<TARGET_FILE:privilege_probe> ${CMAKE_CURRENT_BINARY_DIR}/privilege_test)
  set_tests_properties(privilege_drop_test PROPERTIES LABELS "platform;privileges" TIMEOUT 120)
endif()
