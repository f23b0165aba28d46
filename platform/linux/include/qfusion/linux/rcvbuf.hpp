// Sizing a socket's receive buffer for a burst of frames.
//
// The kernel charges each queued datagram its skb truesize against the
// socket's sk_rcvbuf and drops (SO_RXQ_OVFL counts) what would exceed it.
// A CAN frame costs 768 bytes on x86_64 Linux 6.1, classic or FD (the
// 16- or 72-byte frame plus skb_shared_info in a 512-byte slab, plus the
// sk_buff): the default 212992 bytes hold 278 frames, which is what the HIL
// burst of 3000 met (2722 dropped). kRxFrameBytes rounds that up to 1 KiB
// for other ABIs and kernels.
//
// setsockopt(SO_RCVBUF, v) sets sk_rcvbuf = 2 v, v capped at
// net.core.rmem_max; SO_RCVBUFFORCE (CAP_NET_ADMIN) ignores the cap;
// getsockopt(SO_RCVBUF) reads sk_rcvbuf back.
#pragma once

#include <cstddef>
#include <string>

namespace qfusion::linux_backend {

inline constexpr std::size_t kRxFrameBytes = 1024;

// sk_rcvbuf bytes for `frames` queued frames (saturates at INT_MAX).
std::size_t rcvbuf_bytes_for(std::size_t frames);
// The setsockopt value that asks for sk_rcvbuf >= bytes (half, rounded up).
int rcvbuf_request(std::size_t bytes);

struct RcvbufResult {
  std::size_t wanted = 0;    // sk_rcvbuf asked for
  std::size_t achieved = 0;  // sk_rcvbuf read back
  bool forced = false;       // SO_RCVBUFFORCE was permitted
  long rmem_max = -1;        // net.core.rmem_max (-1: unreadable)
  std::string warning;       // non-empty when achieved < wanted
  std::size_t frames() const { return achieved / kRxFrameBytes; }
};

// Sets fd's receive buffer to at least wanted bytes: SO_RCVBUFFORCE when
// try_force and permitted, else SO_RCVBUF (capped by rmem_max); reads the
// result back. A shortfall is not an error: the warning names the size
// reached, the frames it holds and the two remedies. false (with error) only
// when the socket refuses SO_RCVBUF itself.
bool size_receive_buffer(int fd, std::size_t wanted, bool try_force, RcvbufResult& out, std::string& error);

// /proc/sys/net/core/rmem_max, -1 when unreadable.
long read_rmem_max();

}  // namespace qfusion::linux_backend
