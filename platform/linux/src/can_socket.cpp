#include "qfusion/linux/can_socket.hpp"

#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <linux/net_tstamp.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "qfusion/linux/clock_map.hpp"

#ifndef SO_RXQ_OVFL
#define SO_RXQ_OVFL 40
#endif

namespace qfusion::linux_backend {

namespace {
std::string syserr(const std::string& what) { return what + ": " + std::strerror(errno); }

// Room for SO_TIMESTAMPING (3 x 16-byte timespec, or 3 x __kernel_timespec),
// SO_TIMESTAMPNS and SO_RXQ_OVFL, with headroom for messages we do not know.
constexpr std::size_t kControlBytes = CMSG_SPACE(3 * 16) + CMSG_SPACE(16) + CMSG_SPACE(4) + 128;
}  // namespace

CanSocket::~CanSocket() { close(); }

void CanSocket::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

bool CanSocket::open(const CanSocketConfig& cfg, std::string& error) {
  close();
  fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd_ < 0) {
    error = syserr("socket(PF_CAN, SOCK_RAW, CAN_RAW) (is the 'can' / 'can-raw' module loaded?)");
    return false;
  }
  if (cfg.interface.size() >= IFNAMSIZ) {
    error = "can.interface '" + cfg.interface + "' is longer than " + std::to_string(IFNAMSIZ - 1);
    close();
    return false;
  }
  const unsigned ifindex = if_nametoindex(cfg.interface.c_str());
  if (ifindex == 0) {
    error = syserr("can.interface '" + cfg.interface + "'");
    close();
    return false;
  }

  // Input id filter: exact match on id and frame format; RTR frames excluded.
  std::vector<can_filter> filters;
  filters.reserve(cfg.rx_ids.size());
  if (cfg.accept_all) filters.push_back(can_filter{0, 0});
  for (std::uint32_t id : cfg.accept_all ? std::vector<std::uint32_t>{} : cfg.rx_ids) {
    can_filter f{};
    f.can_id = id & ~CAN_RTR_FLAG;
    f.can_mask = (id & CAN_EFF_FLAG) ? (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_EFF_MASK)
                                     : (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_SFF_MASK);
    filters.push_back(f);
  }
  if (setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, filters.empty() ? nullptr : filters.data(),
                 static_cast<socklen_t>(filters.size() * sizeof(can_filter))) < 0) {
    error = syserr("CAN_RAW_FILTER");
    close();
    return false;
  }
  if (cfg.error_frames) {
    can_err_mask_t mask = CAN_ERR_CRTL | CAN_ERR_BUSOFF | CAN_ERR_RESTARTED | CAN_ERR_BUSERROR |
                          CAN_ERR_PROT | CAN_ERR_TX_TIMEOUT;
    if (setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &mask, sizeof mask) < 0) {
      error = syserr("CAN_RAW_ERR_FILTER");
      close();
      return false;
    }
  }
  const int own = cfg.recv_own_msgs ? 1 : 0;
  if (setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &own, sizeof own) < 0) {
    error = syserr("CAN_RAW_RECV_OWN_MSGS");
    close();
    return false;
  }
  if (cfg.rcvbuf > 0) {
    if (setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &cfg.rcvbuf, sizeof cfg.rcvbuf) < 0) {
      error = syserr("SO_RCVBUF");
      close();
      return false;
    }
  }
  const int one = 1;
  if (setsockopt(fd_, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one) < 0) {
    error = syserr("SO_RXQ_OVFL");
    close();
    return false;
  }
  mode_ = StampMode::None;
  if (cfg.timestamping) {
    const int flags = SOF_TIMESTAMPING_RX_SOFTWARE | SOF_TIMESTAMPING_SOFTWARE | SOF_TIMESTAMPING_RX_HARDWARE |
                      SOF_TIMESTAMPING_RAW_HARDWARE;
    if (setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPING, &flags, sizeof flags) == 0) mode_ = StampMode::Timestamping;
  }
  if (mode_ == StampMode::None) {
    if (setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one) == 0) mode_ = StampMode::TimestampNs;
  }

  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(ifindex);
  if (bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) {
    error = syserr("bind to " + cfg.interface);
    close();
    return false;
  }
  return true;
}

std::size_t CanSocket::drain(CanRx* out, std::size_t max) {
  c_.drains++;
  std::size_t n = 0;
  alignas(cmsghdr) unsigned char control[kControlBytes];
  while (n < max) {
    can_frame frame{};
    iovec iov{&frame, sizeof frame};
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof control;
    const ssize_t r = recvmsg(fd_, &msg, MSG_DONTWAIT);
    if (r < 0) {
      if (errno == EINTR) continue;
      if (errno != EAGAIN && errno != EWOULDBLOCK) c_.rx_errors++;
      break;
    }
    const Ns mono = mono_now();
    if (static_cast<std::size_t>(r) < sizeof(can_frame)) {
      c_.rx_short++;
      continue;
    }
    CanRx& rx = out[n++];
    rx.id = frame.can_id;
    rx.dlc = frame.can_dlc;
    std::memcpy(rx.data, frame.data, sizeof rx.data);
    rx.mono_read = mono;
    rx.meta = parse_rx_meta(msg);
    if (rx.meta.truncated) c_.rx_ctrunc++;
    c_.rx_frames++;
    if (frame.can_id & CAN_ERR_FLAG) c_.rx_error_frames++;
  }
  return n;
}

bool CanSocket::send(std::uint32_t id, std::uint8_t dlc, const std::uint8_t data[8]) {
  can_frame f{};
  f.can_id = id;
  f.can_dlc = dlc > 8 ? 8 : dlc;
  std::memcpy(f.data, data, 8);
  for (;;) {
    const ssize_t w = ::write(fd_, &f, sizeof f);
    if (w == static_cast<ssize_t>(sizeof f)) {
      c_.tx_frames++;
      return true;
    }
    if (w < 0 && errno == EINTR) continue;
    if (w < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS)) {
      c_.tx_dropped++;
    } else {
      c_.tx_errors++;
    }
    return false;
  }
}

}  // namespace qfusion::linux_backend
