# platform/: the wire protocol, the daemon's configuration, the Linux backend
# (SocketCAN, libgpiod, epoll loop) and the programs qfusiond / qfusion-replay.
foreach(part protocol config linux app)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
