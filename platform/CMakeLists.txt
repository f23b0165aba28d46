# platform/: the wire protocol, the daemon's configuration, the pipeline both
# backends share, the Linux backend (SocketCAN, libgpiod, epoll loop), the
# simulated backend, the monitor's parts and the programs qfusiond /
# qfusion-replay / qfusion-monitor.
foreach(part protocol config pipeline linux simulated monitor app)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
