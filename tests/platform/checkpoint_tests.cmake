# Checkpoint files, the writer thread, and THE KILL TEST (qfusiond SIGKILLed
# 100 times at random moments; docs/checkpoints.md).
if(TARGET qfusion_linux)
  qfusion_add_test(checkpoint_file_tests
    SOURCES ${CMAKE_CURRENT_LIST_DIR}/checkpoint_file_test.cpp
    LIBS qfusion::linux
    LABELS "platform;checkpoint")
endif()

# The kill test exercises the host kernel's process and file semantics: it
# runs in the native presets (host, asan, clang), not under qemu-user.
if(TARGET qfusiond AND NOT CMAKE_CROSSCOMPILING)
  add_test(NAME checkpoint_kill_test
           COMMAND bash ${CMAKE_CURRENT_LIST_DIR}/checkpoint_kill_test.sh $<TARGET_FILE:qfusiond>
                   ${CMAKE_CURRENT_BINARY_DIR}/kill_test 100 20261212)
  set_tests_properties(checkpoint_kill_test PROPERTIES LABELS "platform;checkpoint;kill" TIMEOUT 120)
endif()
