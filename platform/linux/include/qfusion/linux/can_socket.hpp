// Raw SocketCAN socket for the daemon's input and output frames.
//
//   * bound to one interface, CAN_RAW_FILTER = the configured input ids
//     (exact match, 11- or 29-bit), CAN_RAW_ERR_FILTER = the bus-state
//     classes (controller, bus-off, restarted) when error_frames is on;
//   * receive stamps: SO_TIMESTAMPING (software rx + hardware rx when the
//     driver provides them), falling back to SO_TIMESTAMPNS; SO_RXQ_OVFL;
//   * receive buffer sized for can.rx_burst_frames unread frames
//     (rcvbuf.hpp: SO_RCVBUFFORCE when permitted, else SO_RCVBUF up to
//     net.core.rmem_max, with a warning when short);
//   * non-blocking: drain() reads with recvmmsg() (RxBatch, up to 64
//     datagrams a call, each with its own stamps and drop count) until
//     EAGAIN into fixed buffers (no allocation), send() is one write() per
//     frame;
//   * CAN FD (fd = true): CAN_RAW_FD_FRAMES, reads a struct canfd_frame; the
//     datagram's length tells the frame type (CANFD_MTU: FD, CAN_MTU:
//     classic, both delivered); open() refuses an interface whose MTU is
//     not CANFD_MTU (72), the kernel would never pass an FD frame on it.
// Stamps come out raw (CLOCK_REALTIME); ClockMapper maps them.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "qfusion/linux/rcvbuf.hpp"
#include "qfusion/linux/rx_meta.hpp"

namespace qfusion::linux_backend {

struct CanSocketConfig {
  std::string interface = "vcan0";
  std::vector<std::uint32_t> rx_ids;  // Linux can_id convention (CAN_EFF_FLAG for 29-bit)
  bool accept_all = false;             // no id filter: every data frame (rx_ids ignored)
  bool error_frames = true;            // subscribe to bus-state error frames
  bool timestamping = true;            // SO_TIMESTAMPING; false: SO_TIMESTAMPNS only
  std::size_t rx_burst_frames = 0;     // receive buffer for this many unread frames; 0 = kernel default
  bool recv_own_msgs = false;          // receive our own transmitted frames (tests)
  bool fd = false;                     // CAN FD: CAN_RAW_FD_FRAMES, needs interface MTU 72
};

// Frame sizes on the socket (<linux/can.h>'s CAN_MTU / CANFD_MTU, restated
// so callers need not include it) and the FD payload limit.
inline constexpr std::size_t kCanMtu = 16;
inline constexpr std::size_t kCanFdMtu = 72;
inline constexpr std::size_t kCanFdMaxLen = 64;

// What a recvmsg() length means on a raw CAN socket.
enum class RxKind : std::uint8_t { Classic, Fd, Short };
// fd_enabled: the socket has CAN_RAW_FD_FRAMES (else a 72-byte read cannot
// happen and is treated as classic-sized or short like any other length).
RxKind classify_rx_length(long bytes, bool fd_enabled);

// The FD lengths a DLC can encode: 0..8, 12, 16, 20, 24, 32, 48, 64.
// Rounds len up to the next valid one (65+ -> 64).
std::uint8_t fd_valid_len(std::size_t len);

// The MTU rule for FD input: "" when mtu fits, else the message.
std::string check_fd_mtu(const std::string& interface, int mtu);

// SIOCGIFMTU of an interface (any socket family answers it); false with a
// message when the interface does not exist.
bool interface_mtu(const std::string& interface, int& mtu, std::string& error);

// One received frame with its metadata.
struct CanRx {
  std::uint32_t id = 0;        // can_id incl. EFF/RTR/ERR flags
  std::uint8_t dlc = 0;        // payload length as received (can_dlc / len), may be != 8
  bool fd = false;             // a CAN FD frame (CANFD_MTU datagram)
  std::uint8_t fd_flags = 0;   // canfd_frame.flags (CANFD_BRS, CANFD_ESI), FD only
  std::uint8_t data[kCanFdMaxLen] = {};  // dlc bytes valid (classic: up to 8)
  std::int64_t mono_read = 0;  // CLOCK_MONOTONIC right after recvmsg (user time)
  RxMeta meta{};
};

// One recvmsg() datagram -> rx (id, dlc, fd, fd_flags, data; the metadata
// is the caller's). Returns the kind; Short leaves rx untouched. A classic
// frame's data beyond byte 8 is zeroed, a length above the frame type's
// maximum is clamped to it.
RxKind parse_can_datagram(const void* datagram, long bytes, bool fd_enabled, CanRx& rx);

enum class StampMode : std::uint8_t { Timestamping, TimestampNs, None };

struct CanSocketCounters {
  std::uint64_t rx_frames = 0;
  std::uint64_t rx_error_frames = 0;
  std::uint64_t rx_fd_frames = 0;   // of rx_frames: CAN FD frames
  std::uint64_t rx_short = 0;       // datagram shorter than a can_frame (ignored)
  std::uint64_t rx_ctrunc = 0;      // control data truncated
  std::uint64_t rx_errors = 0;      // recvmsg errors other than EAGAIN
  std::uint64_t tx_frames = 0;
  std::uint64_t tx_fd_frames = 0;   // of tx_frames: CAN FD frames
  std::uint64_t tx_dropped = 0;     // EAGAIN / ENOBUFS on write
  std::uint64_t tx_errors = 0;
  std::uint64_t drains = 0;
  std::uint64_t rx_batches = 0;     // recvmmsg calls that returned datagrams
};

class RxBatch;

class CanSocket {
 public:
  CanSocket();
  ~CanSocket();
  CanSocket(const CanSocket&) = delete;
  CanSocket& operator=(const CanSocket&) = delete;

  // Opens and binds; returns false with a message in `error`.
  bool open(const CanSocketConfig& cfg, std::string& error);
  void close();

  int fd() const { return fd_; }
  StampMode stamp_mode() const { return mode_; }

  // Reads until EAGAIN or `max` frames; returns how many were written to out.
  // A return of `max` means more may be pending (call again).
  std::size_t drain(CanRx* out, std::size_t max);

  // One write() of a classic frame (dlc <= 8, 8 data bytes read); false when
  // the frame could not be queued (counted).
  bool send(std::uint32_t id, std::uint8_t dlc, const std::uint8_t data[8]);
  // One write() of a CAN FD frame: len bytes of data (rounded up to a valid
  // FD length, padded with 0), with the bit-rate switch flag when brs.
  // Needs an FD socket (fd = true); false (counted in tx_errors) otherwise.
  bool send_fd(std::uint32_t id, std::uint8_t len, const std::uint8_t* data, bool brs = true);
  bool fd_enabled() const { return fd_enabled_; }

  const CanSocketCounters& counters() const { return c_; }
  // The receive buffer as sized by open() (wanted 0: kernel default kept).
  const RcvbufResult& rcvbuf() const { return rcvbuf_; }

 private:
  int fd_ = -1;
  StampMode mode_ = StampMode::None;
  bool fd_enabled_ = false;
  CanSocketCounters c_{};
  RcvbufResult rcvbuf_{};
  std::unique_ptr<RxBatch> batch_;
  bool write_frame(const void* frame, std::size_t size);
};

}  // namespace qfusion::linux_backend
