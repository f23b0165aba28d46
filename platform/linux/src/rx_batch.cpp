#include "qfusion/linux/rx_batch.hpp"

#include <linux/can.h>
#include <sys/socket.h>

#include <cerrno>
#include <cstring>

#include "qfusion/linux/clock_map.hpp"

namespace qfusion::linux_backend {

namespace {
// Room for SO_TIMESTAMPING (3 x 16-byte timespec, or 3 x __kernel_timespec),
// SO_TIMESTAMPNS and SO_RXQ_OVFL, with headroom for messages we do not know.
constexpr std::size_t kControlBytes = CMSG_SPACE(3 * 16) + CMSG_SPACE(16) + CMSG_SPACE(4) + 128;
}  // namespace

struct RxBatch::Slots {
  canfd_frame frame[kRxBatch];  // a classic can_frame is its prefix
  alignas(cmsghdr) unsigned char control[kRxBatch][kControlBytes];
  iovec iov[kRxBatch];
  mmsghdr msg[kRxBatch];
};

RxBatch::RxBatch() : s_(std::make_unique<Slots>()) {
  for (std::size_t i = 0; i < kRxBatch; ++i) s_->iov[i] = iovec{&s_->frame[i], sizeof(canfd_frame)};
}

RxBatch::~RxBatch() = default;

std::size_t RxBatch::drain(int fd, bool fd_enabled, CanRx* out, std::size_t max, CanSocketCounters& c) {
  std::size_t n = 0;
  while (n < max) {
    const std::size_t want = max - n < kRxBatch ? max - n : kRxBatch;
    for (std::size_t i = 0; i < want; ++i) {  // recvmmsg overwrites the lengths and flags
      msghdr& h = s_->msg[i].msg_hdr;
      h = msghdr{};
      h.msg_iov = &s_->iov[i];
      h.msg_iovlen = 1;
      h.msg_control = s_->control[i];
      h.msg_controllen = kControlBytes;
      s_->msg[i].msg_len = 0;
    }
    const int r = recvmmsg(fd, s_->msg, static_cast<unsigned>(want), MSG_DONTWAIT, nullptr);
    if (r < 0) {
      if (errno == EINTR) continue;
      if (errno != EAGAIN && errno != EWOULDBLOCK) c.rx_errors++;
      break;
    }
    if (r == 0) break;
    c.rx_batches++;
    const Ns mono = mono_now();
    for (int i = 0; i < r; ++i) {
      CanRx& rx = out[n];
      const RxKind kind =
          parse_can_datagram(&s_->frame[i], static_cast<long>(s_->msg[i].msg_len), fd_enabled, rx);
      if (kind == RxKind::Short) {
        c.rx_short++;
        continue;
      }
      n++;
      if (kind == RxKind::Fd) c.rx_fd_frames++;
      rx.mono_read = mono;
      rx.meta = parse_rx_meta(s_->msg[i].msg_hdr);
      if (rx.meta.truncated) c.rx_ctrunc++;
      c.rx_frames++;
      if (rx.id & CAN_ERR_FLAG) c.rx_error_frames++;
    }
    if (static_cast<std::size_t>(r) < want) break;  // the queue is empty
  }
  return n;
}

}  // namespace qfusion::linux_backend
