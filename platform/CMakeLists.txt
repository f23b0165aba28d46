# platform/: the wire protocol, the daemon's configuration, the pipeline both
# backends share, the Linux backend (SocketCAN, libgpiod, epoll loop), the
# simulated backend and the programs qfusiond / qfusion-replay.
foreach(part protocol config pipeline linux simulated app)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
