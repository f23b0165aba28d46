# cmake -DLINKS="a|b|..." -P check_daemon_links.cmake
# Fails when qfusiond's link closure (LINKS, from app_tests.cmake) holds a
# library with the studies code: any target named *studies*, or the whole
# simulator library qfusion_sim (a backend links qfusion_sim_model only).
string(REPLACE "|" ";" links "${LINKS}")
if(NOT links)
  message(FATAL_ERROR "no link libraries given: the closure of qfusiond was not computed")
endif()
set(bad "")
foreach(lib ${links})
  if(lib MATCHES "studies" OR lib STREQUAL "qfusion_sim")
    list(APPEND bad ${lib})
  endif()
endforeach()
if(bad)
  message(FATAL_ERROR "qfusiond links ${bad}: that library holds Monte Carlo, Allan or campaign code "
                      "(link qfusion_sim_model)\nall of qfusiond's link libraries: ${links}")
endif()
message(STATUS "qfusiond links none of the studies: ${links}")
