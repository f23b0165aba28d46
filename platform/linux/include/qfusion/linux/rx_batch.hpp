// Batched receive of CAN datagrams: one recvmmsg() takes up to kRxBatch
// datagrams, each into its own frame buffer with its own control buffer, so
// every frame keeps its own receive stamps and SO_RXQ_OVFL count. Works on
// any datagram socket (the unit tests use a socketpair and UDP loopback).
// The arrays are allocated once (set-up); drain() allocates nothing.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>

#include "qfusion/linux/can_socket.hpp"

struct mmsghdr;

namespace qfusion::linux_backend {

inline constexpr std::size_t kRxBatch = 64;

class RxBatch {
 public:
  RxBatch();
  ~RxBatch();
  RxBatch(const RxBatch&) = delete;
  RxBatch& operator=(const RxBatch&) = delete;

  // Reads until EAGAIN or `max` frames into out (parse_can_datagram, the
  // control messages by parse_rx_meta; mono_read = CLOCK_MONOTONIC after the
  // recvmmsg that read it); counts into c (rx_frames, rx_fd_frames,
  // rx_error_frames, rx_short, rx_ctrunc, rx_errors, rx_batches). Returns
  // the frames written; `max` means more may be pending.
  std::size_t drain(int fd, bool fd_enabled, CanRx* out, std::size_t max, CanSocketCounters& c);

 private:
  struct Slots;
  std::unique_ptr<Slots> s_;
};

}  // namespace qfusion::linux_backend
