#include "qfusion/linux/bus_state.hpp"

#include <linux/can.h>
#include <linux/can/error.h>

namespace qfusion::linux_backend {

void BusMonitor::on_error_frame(std::uint32_t can_id, const std::uint8_t data[8]) {
  c_.error_frames++;
  bool classified = false;
  if (can_id & CAN_ERR_BUSOFF) {
    state_ = BusState::BusOff;
    c_.bus_offs++;
    classified = true;
  }
  if (can_id & CAN_ERR_RESTARTED) {
    state_ = BusState::Active;
    sticky_ |= bus_health::kRestarted;
    c_.restarts++;
    classified = true;
  }
  if (can_id & CAN_ERR_CRTL) {
    const std::uint8_t d1 = data[1];
    if (d1 & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) {
      if (state_ != BusState::BusOff) state_ = BusState::Passive;
      c_.passives++;
    } else if (d1 & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING)) {
      if (state_ != BusState::BusOff) state_ = BusState::Warning;
      c_.warnings++;
    }
#ifdef CAN_ERR_CRTL_ACTIVE
    if (d1 & CAN_ERR_CRTL_ACTIVE) state_ = BusState::Active;
#endif
    if (d1 & (CAN_ERR_CRTL_RX_OVERFLOW | CAN_ERR_CRTL_TX_OVERFLOW)) {
      c_.controller_overflows++;
      sticky_ |= bus_health::kRxOverflow;
    }
    classified = true;
  }
  if (!classified) {
    c_.other++;
    sticky_ |= bus_health::kErrors;
  } else if ((can_id & ~(CAN_ERR_FLAG | CAN_ERR_BUSOFF | CAN_ERR_RESTARTED | CAN_ERR_CRTL)) != 0) {
    c_.other++;
    sticky_ |= bus_health::kErrors;
  }
}

void BusMonitor::on_socket_overflow(std::uint32_t cumulative) {
  if (cumulative != last_ovfl_) {
    socket_drops_ += static_cast<std::uint32_t>(cumulative - last_ovfl_);
    last_ovfl_ = cumulative;
    sticky_ |= bus_health::kRxOverflow;
  }
}

std::uint8_t BusMonitor::health() const {
  std::uint8_t h = sticky_;
  if (state_ >= BusState::Warning) h |= bus_health::kWarning;
  if (state_ >= BusState::Passive) h |= bus_health::kPassive;
  if (state_ == BusState::BusOff) h |= bus_health::kBusOff;
  return h;
}

std::uint8_t BusMonitor::take_health() {
  const std::uint8_t h = health();
  sticky_ = 0;
  return h;
}

}  // namespace qfusion::linux_backend
