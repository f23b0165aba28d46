// CAN FD reception and the FD set-up rules of the raw socket, without a CAN
// kernel: the datagram parsing on hand-built frames, the FD length rule, the
// interface MTU rule (SIOCGIFMTU on the loopback interface, which every
// kernel has). The kernel path (vcan with MTU 72) is tests/hil/t60_fd_4khz.sh.
#include <linux/can.h>

#include <catch2/catch.hpp>
#include <cstring>
#include <string>

#include "qfusion/linux/can_socket.hpp"

using namespace qfusion::linux_backend;

TEST_CASE("can fd: the datagram length tells an FD frame from a classic one") {
  CHECK(classify_rx_length(CANFD_MTU, true) == RxKind::Fd);
  CHECK(classify_rx_length(CAN_MTU, true) == RxKind::Classic);
  CHECK(classify_rx_length(CAN_MTU, false) == RxKind::Classic);
  // Without CAN_RAW_FD_FRAMES the kernel never delivers 72 bytes: not a frame.
  CHECK(classify_rx_length(CANFD_MTU, false) == RxKind::Short);
  for (long b : {0L, 1L, 8L, 15L, 17L, 71L, 73L, 4096L}) CHECK(classify_rx_length(b, true) == RxKind::Short);
}

TEST_CASE("can fd: an FD datagram fills all its payload, length and flags") {
  canfd_frame f{};
  f.can_id = 0x101;
  f.len = 48;
  f.flags = CANFD_BRS;
  for (int i = 0; i < 64; ++i) f.data[i] = static_cast<std::uint8_t>(i + 1);
  CanRx rx;
  REQUIRE(parse_can_datagram(&f, CANFD_MTU, true, rx) == RxKind::Fd);
  CHECK(rx.id == 0x101u);
  CHECK(rx.fd);
  CHECK(rx.dlc == 48);
  CHECK(rx.fd_flags == CANFD_BRS);
  for (int i = 0; i < 64; ++i) CHECK(rx.data[i] == i + 1);
}

TEST_CASE("can fd: a classic datagram on an FD socket stays classic, bytes 8.. zeroed") {
  can_frame f{};
  f.can_id = 0x100;
  f.can_dlc = 8;
  for (int i = 0; i < 8; ++i) f.data[i] = static_cast<std::uint8_t>(0xA0 + i);
  CanRx rx;
  std::memset(rx.data, 0xEE, sizeof rx.data);  // left over from an earlier FD frame
  rx.fd = true;
  rx.fd_flags = 3;
  REQUIRE(parse_can_datagram(&f, CAN_MTU, true, rx) == RxKind::Classic);
  CHECK_FALSE(rx.fd);
  CHECK(rx.fd_flags == 0);
  CHECK(rx.dlc == 8);
  for (int i = 0; i < 8; ++i) CHECK(rx.data[i] == 0xA0 + i);
  for (int i = 8; i < 64; ++i) CHECK(rx.data[i] == 0);
}

TEST_CASE("can fd: a length beyond the frame type's maximum is clamped, a short datagram leaves rx alone") {
  canfd_frame f{};
  f.can_id = 0x101;
  f.len = 200;  // corrupt: no such FD length
  CanRx rx;
  REQUIRE(parse_can_datagram(&f, CANFD_MTU, true, rx) == RxKind::Fd);
  CHECK(rx.dlc == 64);
  can_frame c{};
  c.can_dlc = 15;  // classic DLC codes 9..15 mean 8 bytes
  REQUIRE(parse_can_datagram(&c, CAN_MTU, true, rx) == RxKind::Classic);
  CHECK(rx.dlc == 8);
  rx.id = 0x7;
  CHECK(parse_can_datagram(&c, 9, true, rx) == RxKind::Short);
  CHECK(rx.id == 0x7u);
}

TEST_CASE("can fd: lengths round up to the ones a DLC can encode") {
  for (std::size_t l = 0; l <= 8; ++l) CHECK(fd_valid_len(l) == l);
  CHECK(fd_valid_len(9) == 12);
  CHECK(fd_valid_len(12) == 12);
  CHECK(fd_valid_len(13) == 16);
  CHECK(fd_valid_len(25) == 32);
  CHECK(fd_valid_len(33) == 48);
  CHECK(fd_valid_len(48) == 48);
  CHECK(fd_valid_len(49) == 64);
  CHECK(fd_valid_len(64) == 64);
  CHECK(fd_valid_len(300) == 64);
}

TEST_CASE("can fd: an interface whose MTU is not 72 is refused with the fix in the message") {
  CHECK(check_fd_mtu("vcan0", 72).empty());
  const std::string classic = check_fd_mtu("vcan0", 16);
  CHECK(classic.find("can.fd") != std::string::npos);
  CHECK(classic.find("MTU 16") != std::string::npos);
  CHECK(classic.find("classic CAN") != std::string::npos);
  CHECK(classic.find("ip link set vcan0 mtu 72") != std::string::npos);
  CHECK(classic.find("fd on") != std::string::npos);
  CHECK_FALSE(check_fd_mtu("can0", 65536).empty());
}

TEST_CASE("can fd: SIOCGIFMTU reads the loopback MTU, a missing interface is an error") {
  int mtu = 0;
  std::string err;
  REQUIRE(interface_mtu("lo", mtu, err));
  CHECK(mtu >= 68);  // IPv4's minimum: lo is never a CAN interface
  CHECK_FALSE(check_fd_mtu("lo", mtu).empty());
  CHECK_FALSE(interface_mtu("qfnone0", mtu, err));
  CHECK(err.find("qfnone0") != std::string::npos);
  err.clear();
  CHECK_FALSE(interface_mtu("an-interface-name-far-too-long", mtu, err));
  CHECK_FALSE(err.empty());
}

TEST_CASE("can fd: a socket that is not open sends no FD frame, and counts it") {
  CanSocket s;
  const std::uint8_t data[64] = {};
  CHECK_FALSE(s.fd_enabled());
  CHECK_FALSE(s.send_fd(0x101, 48, data));
  CHECK(s.counters().tx_errors == 1);
  CHECK(s.counters().tx_fd_frames == 0);
}
