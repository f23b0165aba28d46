#include <linux/can.h>
#include <linux/can/error.h>

#include <catch2/catch.hpp>

#include "qfusion/linux/bus_state.hpp"

using namespace qfusion::linux_backend;

TEST_CASE("bus state: warning, passive, bus-off, restarted from error frames") {
  BusMonitor m;
  std::uint8_t d[8] = {};
  CHECK(m.state() == BusState::Active);
  CHECK(m.health() == 0);

  d[1] = CAN_ERR_CRTL_RX_WARNING;
  m.on_error_frame(CAN_ERR_FLAG | CAN_ERR_CRTL, d);
  CHECK(m.state() == BusState::Warning);
  CHECK((m.health() & bus_health::kWarning) != 0);
  CHECK((m.health() & bus_health::kPassive) == 0);

  d[1] = CAN_ERR_CRTL_TX_PASSIVE;
  m.on_error_frame(CAN_ERR_FLAG | CAN_ERR_CRTL, d);
  CHECK(m.state() == BusState::Passive);
  CHECK((m.health() & bus_health::kPassive) != 0);

  d[1] = 0;
  m.on_error_frame(CAN_ERR_FLAG | CAN_ERR_BUSOFF, d);
  CHECK(m.state() == BusState::BusOff);
  CHECK((m.health() & bus_health::kBusOff) != 0);

  m.on_error_frame(CAN_ERR_FLAG | CAN_ERR_RESTARTED, d);
  CHECK(m.state() == BusState::Active);
  const std::uint8_t h = m.take_health();
  CHECK((h & bus_health::kRestarted) != 0);
  CHECK((h & bus_health::kBusOff) == 0);
  CHECK(m.take_health() == 0);  // sticky bits cleared
  CHECK(m.counters().bus_offs == 1);
  CHECK(m.counters().restarts == 1);
  CHECK(m.counters().error_frames == 4);
}

TEST_CASE("bus state: socket overflow counter is cumulative") {
  BusMonitor m;
  m.on_socket_overflow(0);
  CHECK(m.socket_drops() == 0);
  m.on_socket_overflow(5);
  m.on_socket_overflow(5);
  m.on_socket_overflow(12);
  CHECK(m.socket_drops() == 12);
  CHECK((m.take_health() & bus_health::kRxOverflow) != 0);
  CHECK(m.take_health() == 0);
  m.on_socket_overflow(0xFFFFFFFFu);  // wraps
  m.on_socket_overflow(3);
  CHECK(m.socket_drops() == std::uint64_t{0xFFFFFFFFu} + 4);
}
