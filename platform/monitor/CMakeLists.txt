# qfusion-monitor's parts: the frame-to-state model, the screen layout and the
# sources (candump log, SocketCAN) as a library the tests link; the ncurses
# view apart, so the model builds where ncurses is missing.
add_library(qfusion_monitor STATIC
  src/monitor_state.cpp
  src/playback_clock.cpp
  src/candump_source.cpp
  src/flag_names.cpp
  src/screen_layout.cpp
)
add_library(qfusion::monitor ALIAS qfusion_monitor)
target_include_directories(qfusion_monitor PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qfusion_monitor PUBLIC qfusion::protocol PRIVATE qfusion::warnings)
if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
  target_sources(qfusion_monitor PRIVATE src/socketcan_source.cpp)
endif()

# The terminal view: only with ncurses (Debian libncurses-dev).
set(CURSES_NEED_NCURSES TRUE)
find_package(Curses)
if(CURSES_FOUND)
  add_library(qfusion_monitor_view STATIC src/curses_view.cpp)
  add_library(qfusion::monitor_view ALIAS qfusion_monitor_view)
  target_include_directories(qfusion_monitor_view PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                             PRIVATE ${CURSES_INCLUDE_DIRS})
  target_link_libraries(qfusion_monitor_view PRIVATE ${CURSES_LIBRARIES} qfusion::warnings)
else()
  message(STATUS "ncurses not found: qfusion-monitor is not built (scripts/bootstrap.sh installs libncurses-dev)")
endif()
