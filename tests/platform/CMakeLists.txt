# tests/platform: one fragment per part of platform/, each kept by that
# part's author (linux_tests.cmake: the Linux backend; add yours beside it).
foreach(fragment protocol_tests config_tests app_tests linux_tests pipeline_tests checkpoint_tests privilege_tests
                 boundary_tests monitor_tests)
  include(${CMAKE_CURRENT_SOURCE_DIR}/${fragment}.cmake OPTIONAL)
endforeach()
