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
#include "qfusion/linux/rx_batch.hpp"

#ifndef SO_RXQ_OVFL
#define SO_RXQ_OVFL 40
#endif

namespace qfusion::linux_backend {

namespace {
std::string syserr(const std::string& what) { return what + ": " + std::strerror(errno); }

}  // namespace

static_assert(kCanMtu == CAN_MTU && kCanFdMtu == CANFD_MTU && kCanFdMaxLen == CANFD_MAX_DLEN,
              "the restated frame sizes are <linux/can.h>'s");

RxKind classify_rx_length(long bytes, bool fd_enabled) {
  if (fd_enabled && bytes == static_cast<long>(CANFD_MTU)) return RxKind::Fd;
  if (bytes == static_cast<long>(CAN_MTU)) return RxKind::Classic;
  // Neither size: a socket without CAN_RAW_FD_FRAMES never gets 72 bytes,
  // one with it gets exactly 16 or 72; anything else is not a frame.
  return RxKind::Short;
}

RxKind parse_can_datagram(const void* datagram, long bytes, bool fd_enabled, CanRx& rx) {
  const RxKind kind = classify_rx_length(bytes, fd_enabled);
  if (kind == RxKind::Short) return kind;
  canfd_frame frame{};  // a classic can_frame is its prefix (same id, len, data offsets)
  std::memcpy(&frame, datagram, static_cast<std::size_t>(bytes));
  rx.id = frame.can_id;
  rx.fd = kind == RxKind::Fd;
  const std::size_t cap = rx.fd ? CANFD_MAX_DLEN : CAN_MAX_DLEN;
  rx.dlc = static_cast<std::uint8_t>(frame.len > cap ? cap : frame.len);
  rx.fd_flags = rx.fd ? frame.flags : 0;
  std::memcpy(rx.data, frame.data, cap);
  if (cap < sizeof rx.data) std::memset(rx.data + cap, 0, sizeof rx.data - cap);
  return kind;
}

std::uint8_t fd_valid_len(std::size_t len) {
  static constexpr std::uint8_t kLens[] = {8, 12, 16, 20, 24, 32, 48, 64};
  if (len <= 8) return static_cast<std::uint8_t>(len);
  for (std::uint8_t l : kLens)
    if (len <= l) return l;
  return 64;
}

std::string check_fd_mtu(const std::string& interface, int mtu) {
  if (mtu == static_cast<int>(CANFD_MTU)) return "";
  return "can.fd: interface '" + interface + "' has MTU " + std::to_string(mtu) + ", CAN FD needs " +
         std::to_string(CANFD_MTU) + " (" +
         (mtu == static_cast<int>(CAN_MTU) ? "a classic CAN interface: " : "") +
         "'ip link set " + interface + " mtu 72' for vcan, 'ip link set " + interface +
         " type can bitrate ... dbitrate ... fd on' for a controller; or can.fd = false)";
}

bool interface_mtu(const std::string& interface, int& mtu, std::string& error) {
  if (interface.size() >= IFNAMSIZ) {
    error = "interface name '" + interface + "' is longer than " + std::to_string(IFNAMSIZ - 1);
    return false;
  }
  // Any socket answers SIOCGIFMTU; a datagram socket exists on every kernel.
  const int s = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (s < 0) {
    error = syserr("socket(AF_INET, SOCK_DGRAM) for SIOCGIFMTU");
    return false;
  }
  ifreq ifr{};
  std::memcpy(ifr.ifr_name, interface.c_str(), interface.size() + 1);
  const int r = ioctl(s, SIOCGIFMTU, &ifr);
  const int saved = errno;
  ::close(s);
  if (r < 0) {
    errno = saved;
    error = syserr("SIOCGIFMTU of '" + interface + "'");
    return false;
  }
  mtu = ifr.ifr_mtu;
  return true;
}

CanSocket::CanSocket() = default;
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
  rcvbuf_ = RcvbufResult{};
  if (cfg.rx_burst_frames > 0 &&
      !size_receive_buffer(fd_, rcvbuf_bytes_for(cfg.rx_burst_frames), true, rcvbuf_, error)) {
    close();
    return false;
  }
  if (!batch_) batch_ = std::make_unique<RxBatch>();
  const int one = 1;
  if (setsockopt(fd_, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one) < 0) {
    error = syserr("SO_RXQ_OVFL");
    close();
    return false;
  }
  fd_enabled_ = false;
  if (cfg.fd) {
    int mtu = 0;
    if (!interface_mtu(cfg.interface, mtu, error)) {
      close();
      return false;
    }
    if (error = check_fd_mtu(cfg.interface, mtu); !error.empty()) {
      close();
      return false;
    }
    if (setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &one, sizeof one) < 0) {
      error = syserr("CAN_RAW_FD_FRAMES (can.fd = true)");
      close();
      return false;
    }
    fd_enabled_ = true;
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
  return batch_->drain(fd_, fd_enabled_, out, max, c_);
}

bool CanSocket::send(std::uint32_t id, std::uint8_t dlc, const std::uint8_t data[8]) {
  can_frame f{};
  f.can_id = id;
  f.can_dlc = dlc > 8 ? 8 : dlc;
  std::memcpy(f.data, data, 8);
  return write_frame(&f, sizeof f);
}

bool CanSocket::send_fd(std::uint32_t id, std::uint8_t len, const std::uint8_t* data, bool brs) {
  if (!fd_enabled_) {
    c_.tx_errors++;
    return false;
  }
  canfd_frame f{};
  f.can_id = id;
  const std::uint8_t given = len > CANFD_MAX_DLEN ? static_cast<std::uint8_t>(CANFD_MAX_DLEN) : len;
  f.len = fd_valid_len(given);
  f.flags = brs ? CANFD_BRS : 0;
  std::memcpy(f.data, data, given);
  if (!write_frame(&f, sizeof f)) return false;
  c_.tx_fd_frames++;
  return true;
}

bool CanSocket::write_frame(const void* frame, std::size_t size) {
  for (;;) {
    const ssize_t w = ::write(fd_, frame, size);
    if (w == static_cast<ssize_t>(size)) {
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
