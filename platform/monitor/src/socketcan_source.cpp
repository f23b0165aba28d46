#include "qfusion/monitor/socketcan_source.hpp"

#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace qfusion::monitor {

namespace {

can_filter filter_for(std::uint32_t id) {
  can_filter f{};
  f.can_id = id;
  // Match the full id and the frame format (11 / 29 bit), not RTR frames.
  f.can_mask = ((id & CAN_EFF_FLAG) != 0 ? CAN_EFF_MASK : CAN_SFF_MASK) | CAN_EFF_FLAG | CAN_RTR_FLAG;
  return f;
}

}  // namespace

SocketCanSource::~SocketCanSource() {
  if (fd_ >= 0) ::close(fd_);
}

bool SocketCanSource::open(const std::string& interface, const protocol::FrameIds& ids, std::string& error) {
  const int s = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (s < 0) {
    error = std::string("CAN socket: ") + std::strerror(errno);
    return false;
  }
  const can_filter filters[2] = {filter_for(ids.fused), filter_for(ids.status)};
  ::setsockopt(s, SOL_CAN_RAW, CAN_RAW_FILTER, filters, sizeof filters);
  // FD-aware: a kernel without CAN FD still delivers classic frames.
  const int on = 1;
  ::setsockopt(s, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on);
  const unsigned index = ::if_nametoindex(interface.c_str());
  if (index == 0) {
    error = "no CAN interface " + interface + ": " + std::strerror(errno);
    ::close(s);
    return false;
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(index);
  if (::bind(s, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    error = "bind " + interface + ": " + std::strerror(errno);
    ::close(s);
    return false;
  }
  fd_ = s;
  return true;
}

bool SocketCanSource::read(protocol::CanFrame& out) {
  canfd_frame f{};
  const ssize_t n = ::read(fd_, &f, sizeof f);
  if (n < 0) {
    if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) ++read_errors_;
    return false;
  }
  if (n != static_cast<ssize_t>(CAN_MTU) && n != static_cast<ssize_t>(CANFD_MTU)) {
    ++read_errors_;
    return false;
  }
  out = protocol::CanFrame{};
  out.id = f.can_id;
  const bool fd = n == static_cast<ssize_t>(CANFD_MTU);
  out.dlc = f.len > (fd ? protocol::kCanFdMaxLen : protocol::kCanMaxLen) ? (fd ? protocol::kCanFdMaxLen : protocol::kCanMaxLen)
                                                                         : f.len;
  std::memcpy(out.data, f.data, out.dlc);
  out.flags = fd ? static_cast<std::uint8_t>((f.flags & (protocol::kCanFdBrs | protocol::kCanFdEsi)) | protocol::kCanFdFdf)
                 : std::uint8_t{0};
  return true;
}

}  // namespace qfusion::monitor
