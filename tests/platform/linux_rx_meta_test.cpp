// Control-message parsing by type (never by offset), on synthetic buffers
// in every layout the kernel can send, and on a real UDP loopback socket.
#include <arpa/inet.h>
#include <linux/net_tstamp.h>
#include <linux/time_types.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cstring>
#include <vector>

#include "qfusion/linux/clock_map.hpp"
#include "qfusion/linux/rx_meta.hpp"

using namespace qfusion::linux_backend;

namespace {

// Builds a control buffer from (level, type, payload) triples with the
// kernel's own CMSG layout.
struct ControlBuilder {
  alignas(cmsghdr) unsigned char buf[512] = {};
  std::size_t used = 0;
  void add(int level, int type, const void* data, std::size_t len) {
    auto* c = static_cast<cmsghdr*>(static_cast<void*>(buf + used));  // buf is aligned for cmsghdr
    c->cmsg_level = level;
    c->cmsg_type = type;
    c->cmsg_len = CMSG_LEN(len);
    std::memcpy(CMSG_DATA(c), data, len);
    used += CMSG_SPACE(len);
  }
  msghdr msg() {
    msghdr m{};
    m.msg_control = buf;
    m.msg_controllen = used;
    return m;
  }
};

timespec ts(long s, long ns) {
  timespec t{};
  t.tv_sec = s;
  t.tv_nsec = ns;
  return t;
}

}  // namespace

TEST_CASE("rx_meta: SO_TIMESTAMPING (native timespec) software and hardware stamps") {
  ControlBuilder b;
  timespec three[3] = {ts(1700000000, 123456789), ts(0, 0), ts(1700000001, 5)};
  b.add(SOL_SOCKET, SO_TIMESTAMPING_OLD, three, sizeof three);
  msghdr m = b.msg();
  const RxMeta r = parse_rx_meta(m);
  CHECK(r.have_sw);
  CHECK(r.sw_ns == 1700000000123456789LL);
  CHECK(r.have_hw);
  CHECK(r.hw_ns == 1700000001000000005LL);
  CHECK_FALSE(r.have_ovfl);
  CHECK(r.unknown == 0);
}

TEST_CASE("rx_meta: SO_TIMESTAMPING_NEW (64-bit __kernel_timespec, 32-bit ABIs with 64-bit time_t)") {
  ControlBuilder b;
  __kernel_timespec three[3]{};
  three[0].tv_sec = 4102444800LL;  // 2100-01-01: beyond 32-bit time_t
  three[0].tv_nsec = 7;
  b.add(SOL_SOCKET, SO_TIMESTAMPING_NEW, three, sizeof three);
  msghdr m = b.msg();
  const RxMeta r = parse_rx_meta(m);
  CHECK(r.have_sw);
  CHECK(r.sw_ns == 4102444800LL * 1000000000LL + 7);
  CHECK_FALSE(r.have_hw);  // zero stamp = not provided
}

TEST_CASE("rx_meta: order does not matter, SO_RXQ_OVFL is read, unknown messages are skipped") {
  ControlBuilder b;
  const std::uint32_t drops = 42;
  const int junk = 7;
  b.add(SOL_SOCKET, SO_RXQ_OVFL, &drops, sizeof drops);
  b.add(SOL_IP, 99, &junk, sizeof junk);       // unknown level
  b.add(SOL_SOCKET, 1234, &junk, sizeof junk);  // unknown type
  timespec one = ts(10, 20);
  b.add(SOL_SOCKET, SO_TIMESTAMPNS_OLD, &one, sizeof one);
  msghdr m = b.msg();
  const RxMeta r = parse_rx_meta(m);
  CHECK(r.have_ovfl);
  CHECK(r.ovfl == 42);
  CHECK(r.have_sw);
  CHECK(r.sw_ns == 10'000'000'020LL);
  CHECK(r.unknown == 2);
}

TEST_CASE("rx_meta: SO_TIMESTAMPNS_NEW and a short payload that must be ignored") {
  ControlBuilder b;
  __kernel_timespec one{};
  one.tv_sec = 5;
  one.tv_nsec = 6;
  b.add(SOL_SOCKET, SO_TIMESTAMPNS_NEW, &one, sizeof one);
  const std::uint16_t too_short = 1;
  b.add(SOL_SOCKET, SO_RXQ_OVFL, &too_short, sizeof too_short);
  msghdr m = b.msg();
  const RxMeta r = parse_rx_meta(m);
  CHECK(r.have_sw);
  CHECK(r.sw_ns == 5'000'000'006LL);
  CHECK_FALSE(r.have_ovfl);
}

TEST_CASE("rx_meta: empty and truncated control data") {
  msghdr m{};
  RxMeta r = parse_rx_meta(m);
  CHECK_FALSE(r.have_sw);
  CHECK_FALSE(r.truncated);
  m.msg_flags = MSG_CTRUNC;
  r = parse_rx_meta(m);
  CHECK(r.truncated);
}

// [kernel]: needs the real kernel's socket options. qemu-user (the cross
// builds' test runner, Debian 12's qemu 7.2) does not pass SO_TIMESTAMPING
// through (setsockopt fails), so cross builds leave this case out
// (tests/CMakeLists.txt);
// the synthetic cases above cover both layouts there, and tests/hil runs the
// CAN socket on a real kernel.
TEST_CASE("rx_meta: real UDP loopback socket with SO_TIMESTAMPING and SO_RXQ_OVFL", "[kernel]") {
  const int rx = socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK, 0);
  const int tx = socket(AF_INET, SOCK_DGRAM, 0);
  REQUIRE(rx >= 0);
  REQUIRE(tx >= 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  REQUIRE(bind(rx, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0);
  socklen_t al = sizeof a;
  REQUIRE(getsockname(rx, reinterpret_cast<sockaddr*>(&a), &al) == 0);
  const int flags = SOF_TIMESTAMPING_RX_SOFTWARE | SOF_TIMESTAMPING_SOFTWARE;
  REQUIRE(setsockopt(rx, SOL_SOCKET, SO_TIMESTAMPING, &flags, sizeof flags) == 0);
  const int one = 1;
  REQUIRE(setsockopt(rx, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one) == 0);
  const int small = 1;  // the kernel rounds up to its minimum: a few datagrams
  REQUIRE(setsockopt(rx, SOL_SOCKET, SO_RCVBUF, &small, sizeof small) == 0);

  // The kernel turns receive timestamping on through a static key from a work
  // item: datagrams queued in the first moments after setsockopt may carry no
  // stamp (qfusiond then falls back to the user-space time). Warm up first.
  char payload[512] = {};
  for (int i = 0; i < 50; ++i) {
    sendto(tx, payload, 8, 0, reinterpret_cast<sockaddr*>(&a), sizeof a);
    usleep(2000);
    char sink[64];
    alignas(cmsghdr) unsigned char control[256];
    iovec iov{sink, sizeof sink};
    msghdr m{};
    m.msg_iov = &iov;
    m.msg_iovlen = 1;
    m.msg_control = control;
    m.msg_controllen = sizeof control;
    if (recvmsg(rx, &m, 0) >= 0 && parse_rx_meta(m).have_sw) break;
  }
  const Ns before = real_now();
  for (int i = 0; i < 200; ++i)
    sendto(tx, payload, sizeof payload, 0, reinterpret_cast<sockaddr*>(&a), sizeof a);
  const Ns after = real_now();

  // The drop counter is a snapshot taken when a datagram is queued: the ones
  // queued before the overflow carry none, the first one after it carries it.
  auto drain = [&](int& received, RxMeta& last) {
    for (;;) {
      char data[600];
      alignas(cmsghdr) unsigned char control[256];
      iovec iov{data, sizeof data};
      msghdr m{};
      m.msg_iov = &iov;
      m.msg_iovlen = 1;
      m.msg_control = control;
      m.msg_controllen = sizeof control;
      if (recvmsg(rx, &m, 0) < 0) break;
      last = parse_rx_meta(m);
      REQUIRE(last.have_sw);
      CHECK(last.sw_ns >= before - 1'000'000);
      CHECK(last.sw_ns <= real_now() + 1'000'000);
      ++received;
    }
  };
  int received = 0;
  RxMeta last{};
  drain(received, last);
  CHECK(after >= before);
  REQUIRE(received > 0);
  CHECK(received < 200);
  sendto(tx, payload, sizeof payload, 0, reinterpret_cast<sockaddr*>(&a), sizeof a);
  int again = 0;
  drain(again, last);
  CHECK(again == 1);
  close(rx);
  close(tx);
  CHECK(last.have_ovfl);
  CHECK(last.ovfl == static_cast<std::uint32_t>(200 - received));
}
