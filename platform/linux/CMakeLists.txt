# The Linux backend (library qfusion_linux): SocketCAN, libgpiod v1 trigger
# line, clock mapping, real-time set-up, the lock-free log queue and the
# epoll loop of qfusiond. Linux only.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBGPIOD REQUIRED IMPORTED_TARGET libgpiod>=1.6)
pkg_check_modules(LIBCAP REQUIRED IMPORTED_TARGET libcap)
find_package(Threads REQUIRED)

add_library(qfusion_linux STATIC
  src/batch_stamps.cpp
  src/bus_state.cpp
  src/can_socket.cpp
  src/checkpoint_file.cpp
  src/checkpointer.cpp
  src/clock_map.cpp
  src/gpio_trigger.cpp
  src/latency_histogram.cpp
  src/live_loop.cpp
  src/path_policy.cpp
  src/privileges.cpp
  src/recorder.cpp
  src/rcvbuf.cpp
  src/rt_setup.cpp
  src/rx_batch.cpp
  src/sized_thread.cpp
  src/rx_meta.cpp
)
add_library(qfusion::linux ALIAS qfusion_linux)
target_include_directories(qfusion_linux PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qfusion_linux
  PUBLIC qfusion::pipeline qfusion::protocol qfusion::core Threads::Threads
  PRIVATE PkgConfig::LIBGPIOD PkgConfig::LIBCAP qfusion::warnings)
