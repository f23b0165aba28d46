// Raw SocketCAN socket for the daemon's input and output frames.
//
//   * bound to one interface, CAN_RAW_FILTER = the configured input ids
//     (exact match, 11- or 29-bit), CAN_RAW_ERR_FILTER = the bus-state
//     classes (controller, bus-off, restarted) when error_frames is on;
//   * receive stamps: SO_TIMESTAMPING (software rx + hardware rx when the
//     driver provides them), falling back to SO_TIMESTAMPNS; SO_RXQ_OVFL;
//   * non-blocking: drain() reads with recvmsg() until EAGAIN into fixed
//     buffers (no allocation), send() is one write() per frame.
// Stamps come out raw (CLOCK_REALTIME); ClockMapper maps them.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "qfusion/linux/rx_meta.hpp"

namespace qfusion::linux_backend {

struct CanSocketConfig {
  std::string interface = "vcan0";
  std::vector<std::uint32_t> rx_ids;  // Linux can_id convention (CAN_EFF_FLAG for 29-bit)
  bool accept_all = false;             // no id filter: every data frame (rx_ids ignored)
  bool error_frames = true;            // subscribe to bus-state error frames
  bool timestamping = true;            // SO_TIMESTAMPING; false: SO_TIMESTAMPNS only
  int rcvbuf = 0;                      // SO_RCVBUF bytes; 0 = kernel default
  bool recv_own_msgs = false;          // receive our own transmitted frames (tests)
};

// One received frame with its metadata.
struct CanRx {
  std::uint32_t id = 0;        // can_id incl. EFF/RTR/ERR flags
  std::uint8_t dlc = 0;        // as received (can_dlc / len), may be != 8
  std::uint8_t data[8] = {};
  std::int64_t mono_read = 0;  // CLOCK_MONOTONIC right after recvmsg (user time)
  RxMeta meta{};
};

enum class StampMode : std::uint8_t { Timestamping, TimestampNs, None };

struct CanSocketCounters {
  std::uint64_t rx_frames = 0;
  std::uint64_t rx_error_frames = 0;
  std::uint64_t rx_short = 0;       // datagram shorter than a can_frame (ignored)
  std::uint64_t rx_ctrunc = 0;      // control data truncated
  std::uint64_t rx_errors = 0;      // recvmsg errors other than EAGAIN
  std::uint64_t tx_frames = 0;
  std::uint64_t tx_dropped = 0;     // EAGAIN / ENOBUFS on write
  std::uint64_t tx_errors = 0;
  std::uint64_t drains = 0;
};

class CanSocket {
 public:
  CanSocket() = default;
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

  // One write(); false when the frame could not be queued (counted).
  bool send(std::uint32_t id, std::uint8_t dlc, const std::uint8_t data[8]);

  const CanSocketCounters& counters() const { return c_; }

 private:
  int fd_ = -1;
  StampMode mode_ = StampMode::None;
  CanSocketCounters c_{};
};

}  // namespace qfusion::linux_backend
