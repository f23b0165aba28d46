// CAN bus state from SocketCAN error frames (CAN_RAW_ERR_FILTER).
//
// The controller reports state changes as error frames (linux/can/error.h):
//   CAN_ERR_CRTL + data[1] RX/TX_WARNING  -> error warning (TEC/REC >= 96)
//   CAN_ERR_CRTL + data[1] RX/TX_PASSIVE  -> error passive (>= 128)
//   CAN_ERR_CRTL + data[1] ACTIVE         -> back to error active
//   CAN_ERR_BUSOFF                         -> bus-off (>= 256)
//   CAN_ERR_RESTARTED                      -> controller restarted after bus-off
// Other classes (protocol violations, lost arbitration, ack...) only count.
#pragma once

#include <cstdint>

namespace qfusion::linux_backend {

enum class BusState : std::uint8_t { Active = 0, Warning = 1, Passive = 2, BusOff = 3 };

// Health bits the status output carries (see docs/linux-backend.md).
namespace bus_health {
inline constexpr std::uint8_t kWarning = 1u << 0;     // currently error-warning (or worse)
inline constexpr std::uint8_t kPassive = 1u << 1;     // currently error-passive (or worse)
inline constexpr std::uint8_t kBusOff = 1u << 2;      // currently bus-off
inline constexpr std::uint8_t kRestarted = 1u << 3;   // restarted since the last status (sticky)
inline constexpr std::uint8_t kRxOverflow = 1u << 4;  // socket / controller drops since the last status (sticky)
inline constexpr std::uint8_t kErrors = 1u << 5;      // any other error frame since the last status (sticky)
}  // namespace bus_health

struct BusCounters {
  std::uint64_t error_frames = 0;
  std::uint64_t warnings = 0;
  std::uint64_t passives = 0;
  std::uint64_t bus_offs = 0;
  std::uint64_t restarts = 0;
  std::uint64_t controller_overflows = 0;
  std::uint64_t other = 0;
};

class BusMonitor {
 public:
  // One error frame: can_id with CAN_ERR_FLAG set, data[8] as received.
  void on_error_frame(std::uint32_t can_id, const std::uint8_t data[8]);
  // Socket drops reported by SO_RXQ_OVFL (cumulative counter).
  void on_socket_overflow(std::uint32_t cumulative);

  BusState state() const { return state_; }
  // Current + sticky bits; take_health() clears the sticky ones.
  std::uint8_t health() const;
  std::uint8_t take_health();
  const BusCounters& counters() const { return c_; }
  std::uint64_t socket_drops() const { return socket_drops_; }

 private:
  BusState state_ = BusState::Active;
  std::uint8_t sticky_ = 0;
  BusCounters c_{};
  std::uint64_t socket_drops_ = 0;
  std::uint32_t last_ovfl_ = 0;
};

}  // namespace qfusion::linux_backend
