#include "qfusion/linux/rx_meta.hpp"

#include <linux/net_tstamp.h>
#include <linux/time_types.h>
#include <sys/socket.h>
#include <time.h>

#include <cstring>

// Old libc headers may lack the _OLD / _NEW names (asm-generic values).
#ifndef SO_TIMESTAMPNS_OLD
#define SO_TIMESTAMPNS_OLD 35
#endif
#ifndef SO_TIMESTAMPING_OLD
#define SO_TIMESTAMPING_OLD 37
#endif
#ifndef SO_TIMESTAMPNS_NEW
#define SO_TIMESTAMPNS_NEW 64
#endif
#ifndef SO_TIMESTAMPING_NEW
#define SO_TIMESTAMPING_NEW 65
#endif
#ifndef SO_RXQ_OVFL
#define SO_RXQ_OVFL 40
#endif

namespace qfusion::linux_backend {

namespace {

// One struct timespec of the native ABI (SO_*_OLD).
bool native_ts(const unsigned char* p, std::size_t len, std::size_t index, std::int64_t& out) {
  if (len < (index + 1) * sizeof(timespec)) return false;
  timespec ts{};
  std::memcpy(&ts, p + index * sizeof(timespec), sizeof ts);
  out = static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + static_cast<std::int64_t>(ts.tv_nsec);
  return ts.tv_sec != 0 || ts.tv_nsec != 0;
}

// One __kernel_timespec (64-bit sec and nsec on every ABI, SO_*_NEW).
bool kernel_ts(const unsigned char* p, std::size_t len, std::size_t index, std::int64_t& out) {
  if (len < (index + 1) * sizeof(__kernel_timespec)) return false;
  __kernel_timespec ts{};
  std::memcpy(&ts, p + index * sizeof(__kernel_timespec), sizeof ts);
  out = static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + static_cast<std::int64_t>(ts.tv_nsec);
  return ts.tv_sec != 0 || ts.tv_nsec != 0;
}

}  // namespace

RxMeta parse_rx_meta(const msghdr& msg_in) {
  RxMeta m;
  // CMSG_NXTHDR takes a non-const msghdr; it does not modify it.
  msghdr& msg = const_cast<msghdr&>(msg_in);
  m.truncated = (msg.msg_flags & MSG_CTRUNC) != 0;
  for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
    if (c->cmsg_len < CMSG_LEN(0)) break;  // malformed: stop walking
    const auto* data = static_cast<const unsigned char*>(static_cast<const void*>(CMSG_DATA(c)));
    const std::size_t len = c->cmsg_len - CMSG_LEN(0);
    if (c->cmsg_level != SOL_SOCKET) {
      m.unknown++;
      continue;
    }
    switch (c->cmsg_type) {
      case SO_TIMESTAMPING_OLD:
        m.have_sw = native_ts(data, len, 0, m.sw_ns) || m.have_sw;
        m.have_hw = native_ts(data, len, 2, m.hw_ns) || m.have_hw;
        break;
#if SO_TIMESTAMPING_NEW != SO_TIMESTAMPING_OLD
      case SO_TIMESTAMPING_NEW:
        m.have_sw = kernel_ts(data, len, 0, m.sw_ns) || m.have_sw;
        m.have_hw = kernel_ts(data, len, 2, m.hw_ns) || m.have_hw;
        break;
#endif
      case SO_TIMESTAMPNS_OLD:
        if (!m.have_sw) m.have_sw = native_ts(data, len, 0, m.sw_ns);
        break;
#if SO_TIMESTAMPNS_NEW != SO_TIMESTAMPNS_OLD
      case SO_TIMESTAMPNS_NEW:
        if (!m.have_sw) m.have_sw = kernel_ts(data, len, 0, m.sw_ns);
        break;
#endif
      case SO_RXQ_OVFL:
        if (len >= sizeof(std::uint32_t)) {
          std::memcpy(&m.ovfl, data, sizeof m.ovfl);
          m.have_ovfl = true;
        }
        break;
      default:
        m.unknown++;
        break;
    }
  }
  return m;
}

}  // namespace qfusion::linux_backend
