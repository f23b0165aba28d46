// Receive metadata of one datagram (a CAN frame), parsed from the control
// messages of recvmsg().
//
// Parsed BY TYPE: walk CMSG_FIRSTHDR / CMSG_NXTHDR, switch on (level, type),
// check cmsg_len against the payload size, memcpy the payload (CMSG_DATA is
// not aligned for 64-bit fields on every ABI). Never fixed offsets: the kernel
// may add or reorder control messages.
//
// Time layouts handled (each recognised by its type, not by guessing):
//   SO_TIMESTAMPING_OLD  struct scm_timestamping: 3 x struct timespec (native
//                        time_t: 64-bit on 64-bit ABIs, 32-bit on old armhf)
//   SO_TIMESTAMPING_NEW  struct scm_timestamping64: 3 x __kernel_timespec
//                        (64-bit sec, 64-bit nsec), what 32-bit ABIs built with
//                        _TIME_BITS=64 (Debian armhf since trixie) receive
//   SO_TIMESTAMPNS_OLD / _NEW   one timespec / __kernel_timespec
//   SO_RXQ_OVFL          uint32: frames the socket dropped so far (cumulative)
// In scm_timestamping ts[0] is the software stamp, ts[2] the raw hardware
// stamp (ts[1] is deprecated); a zero stamp means "not provided".
#pragma once

#include <cstdint>

struct msghdr;

namespace qfusion::linux_backend {

struct RxMeta {
  bool have_sw = false;       // software (kernel) receive stamp
  bool have_hw = false;       // hardware stamp
  std::int64_t sw_ns = 0;     // CLOCK_REALTIME ns
  std::int64_t hw_ns = 0;     // device time ns (CAN drivers: realtime-based)
  bool have_ovfl = false;
  std::uint32_t ovfl = 0;     // cumulative socket drop counter
  std::uint32_t unknown = 0;  // control messages not recognised (ignored)
  bool truncated = false;     // MSG_CTRUNC: control buffer was too small
};

// Parses the control messages of a received msghdr. Does not allocate.
RxMeta parse_rx_meta(const msghdr& msg);

}  // namespace qfusion::linux_backend
