// The daemon's output frames live from a SocketCAN interface: a raw socket
// with a kernel filter on the fused and status ids (nothing else wakes the
// monitor), non-blocking, CAN FD frames accepted when the kernel has them.
// Stamps: CLOCK_MONOTONIC at read (the age shown is the monitor's own).
#pragma once

#include <cstdint>
#include <string>

#include "qfusion/protocol/can_codec.hpp"

namespace qfusion::monitor {

class SocketCanSource {
 public:
  SocketCanSource() = default;
  SocketCanSource(const SocketCanSource&) = delete;
  SocketCanSource& operator=(const SocketCanSource&) = delete;
  ~SocketCanSource();

  bool open(const std::string& interface, const protocol::FrameIds& ids, std::string& error);
  int fd() const { return fd_; }
  // One pending frame; false when none is queued (EAGAIN) or on a read error
  // (counted in read_errors()).
  bool read(protocol::CanFrame& out);
  std::uint64_t read_errors() const { return read_errors_; }

 private:
  int fd_ = -1;
  std::uint64_t read_errors_ = 0;
};

}  // namespace qfusion::monitor
