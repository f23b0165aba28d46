// Batched receive (RxBatch: recvmmsg) and the receive-buffer sizing of the
// CAN socket, on sockets the host kernel has (a datagram socketpair, UDP
// loopback): vcan exists only in the HIL VM (tests/hil/t30_faults.sh sends
// the real burst).
#include <arpa/inet.h>
#include <fcntl.h>
#include <linux/can.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <climits>
#include <cstring>
#include <string>

#include "qfusion/linux/rcvbuf.hpp"
#include "qfusion/linux/rx_batch.hpp"

using namespace qfusion::linux_backend;

namespace {

// A connected datagram pair; [0] receives (non-blocking).
struct Pair {
  int fd[2] = {-1, -1};
  Pair() {
    REQUIRE(socketpair(AF_UNIX, SOCK_DGRAM, 0, fd) == 0);
    REQUIRE(fcntl(fd[0], F_SETFL, O_NONBLOCK) == 0);
    REQUIRE(fcntl(fd[1], F_SETFL, O_NONBLOCK) == 0);
  }
  ~Pair() {
    for (int f : fd) ::close(f);
  }
  void send_classic(std::uint32_t id) {
    can_frame f{};
    f.can_id = id;
    f.can_dlc = 8;
    std::memcpy(f.data, &id, sizeof id);
    REQUIRE(::send(fd[1], &f, sizeof f, 0) == static_cast<ssize_t>(sizeof f));
  }
  void send_fd(std::uint32_t id) {
    canfd_frame f{};
    f.can_id = id;
    f.len = 64;
    f.flags = CANFD_BRS;
    f.data[63] = 0x5A;
    REQUIRE(::send(fd[1], &f, sizeof f, 0) == static_cast<ssize_t>(sizeof f));
  }
};

}  // namespace

TEST_CASE("rx batch: recvmmsg reads 64 datagrams a call, in order, every kind counted") {
  Pair p;
  constexpr std::uint32_t kN = 150;
  for (std::uint32_t i = 0; i < kN; ++i) p.send_classic(0x100 + i);
  p.send_fd(0x300);
  const char junk[5] = {1, 2, 3, 4, 5};
  REQUIRE(::send(p.fd[1], junk, sizeof junk, 0) == 5);  // neither 16 nor 72 bytes
  p.send_classic(0x400 | CAN_ERR_FLAG);

  RxBatch b;
  CanSocketCounters c{};
  static CanRx out[512];
  const std::size_t n = b.drain(p.fd[0], true, out, 512, c);
  REQUIRE(n == kN + 2);
  for (std::uint32_t i = 0; i < kN; ++i) {
    CHECK(out[i].id == 0x100 + i);
    CHECK(out[i].dlc == 8);
    CHECK_FALSE(out[i].fd);
    std::uint32_t v = 0;
    std::memcpy(&v, out[i].data, sizeof v);
    CHECK(v == 0x100 + i);  // each frame from its own buffer
  }
  CHECK(out[kN].fd);
  CHECK(out[kN].dlc == 64);
  CHECK(out[kN].data[63] == 0x5A);
  CHECK(out[kN].fd_flags == CANFD_BRS);
  CHECK(out[kN + 1].id == (0x400 | CAN_ERR_FLAG));
  CHECK(c.rx_frames == kN + 2);
  CHECK(c.rx_fd_frames == 1);
  CHECK(c.rx_short == 1);
  CHECK(c.rx_error_frames == 1);
  CHECK(c.rx_errors == 0);
  // 153 datagrams: 64 + 64 + 25 (the last call returns short: the queue is empty).
  CHECK(c.rx_batches == 3);
  // Nothing left: the next drain returns 0 without an error.
  CHECK(b.drain(p.fd[0], true, out, 512, c) == 0);
  CHECK(c.rx_errors == 0);
}

TEST_CASE("rx batch: max bounds a drain, the rest waits for the next one") {
  Pair p;
  for (std::uint32_t i = 0; i < 100; ++i) p.send_classic(i);
  RxBatch b;
  CanSocketCounters c{};
  static CanRx out[100];
  CHECK(b.drain(p.fd[0], false, out, 10, c) == 10);
  CHECK(out[9].id == 9);
  CHECK(b.drain(p.fd[0], false, out, 100, c) == 90);
  CHECK(out[0].id == 10);
  CHECK(out[89].id == 99);
  CHECK(c.rx_frames == 100);
  // Without CAN_RAW_FD_FRAMES a 72-byte datagram is not a frame.
  p.send_fd(1);
  CHECK(b.drain(p.fd[0], false, out, 100, c) == 0);
  CHECK(c.rx_short == 1);
}

TEST_CASE("rx batch: every datagram keeps its own stamp and SO_RXQ_OVFL count", "[kernel]") {
  const int rx = socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK, 0);
  const int tx = socket(AF_INET, SOCK_DGRAM, 0);
  REQUIRE(rx >= 0);
  REQUIRE(tx >= 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  REQUIRE(bind(rx, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0);
  socklen_t al = sizeof a;
  REQUIRE(getsockname(rx, reinterpret_cast<sockaddr*>(&a), &al) == 0);
  const int one = 1;
  REQUIRE(setsockopt(rx, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one) == 0);
  REQUIRE(setsockopt(rx, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one) == 0);
  const int small = 8192;  // sk_rcvbuf 16 KiB: about 20 datagrams
  REQUIRE(setsockopt(rx, SOL_SOCKET, SO_RCVBUF, &small, sizeof small) == 0);
  RxBatch b;
  CanSocketCounters c{};
  static CanRx out[512];
  // Receive stamping is switched on by a static key from a work item: wait
  // until a datagram carries a stamp (as the rx_meta test does).
  can_frame f{};
  bool stamped = false;
  for (int i = 0; i < 50 && !stamped; ++i) {
    sendto(tx, &f, sizeof f, 0, reinterpret_cast<sockaddr*>(&a), sizeof a);
    usleep(2000);
    const std::size_t k = b.drain(rx, false, out, 512, c);
    stamped = k > 0 && out[k - 1].meta.have_sw;
  }
  REQUIRE(stamped);
  // Frames are numbered by the order sent (id); a frame's drop count is the
  // drops before it was queued, so id = (frames received before it) + count.
  // Two floods with a partial read between them leave, in one queue, frames
  // queued before any drop (no count) and frames queued after the first
  // flood's drops: one batch must give each its own.
  std::uint32_t next_id = 0, received = 0;
  auto flood = [&](int k) {
    for (int i = 0; i < k; ++i) {
      f.can_id = next_id++;
      sendto(tx, &f, sizeof f, 0, reinterpret_cast<sockaddr*>(&a), sizeof a);
    }
  };
  int with = 0, without = 0;
  auto check = [&](std::size_t k) {
    std::int64_t prev = 0;
    for (std::size_t i = 0; i < k; ++i) {
      REQUIRE(out[i].meta.have_sw);
      // Each its own stamp, in queue order: one sendto() each, microseconds
      // apart, so no two stamps are equal.
      CHECK(out[i].meta.sw_ns > prev);
      prev = out[i].meta.sw_ns;
      const std::uint32_t drops = out[i].meta.have_ovfl ? out[i].meta.ovfl : 0;
      CHECK(out[i].id == received + drops);
      ++(out[i].meta.have_ovfl ? with : without);
      ++received;
    }
  };
  const std::uint32_t warm = next_id = static_cast<std::uint32_t>(c.rx_frames);  // the warm-up frames were read
  received = warm;
  flood(100);
  // Room for more: UDP returns receive memory in steps of a quarter of the
  // buffer, so read over half of what it held.
  const std::size_t first = b.drain(rx, false, out, 12, c);
  REQUIRE(first == 12);
  check(first);
  flood(100);
  const std::size_t got = b.drain(rx, false, out, 512, c);
  REQUIRE(got > 0);
  check(got);
  CHECK(without > 0);  // the queue held frames of both kinds
  CHECK(with > 0);
  // One more datagram carries the final count: received + dropped = sent.
  flood(1);
  usleep(2000);
  REQUIRE(b.drain(rx, false, out, 1, c) == 1);
  REQUIRE(out[0].meta.have_ovfl);
  CHECK(received + 1 + out[0].meta.ovfl == next_id);
  ::close(rx);
  ::close(tx);
}

TEST_CASE("rcvbuf: bytes for a burst and the setsockopt value that asks for them") {
  CHECK(kRxFrameBytes == 1024);
  CHECK(rcvbuf_bytes_for(0) == 0);
  CHECK(rcvbuf_bytes_for(4096) == 4u * 1024 * 1024);
  CHECK(rcvbuf_bytes_for(static_cast<std::size_t>(INT_MAX)) == static_cast<std::size_t>(INT_MAX));  // saturates
  CHECK(rcvbuf_request(4u * 1024 * 1024) == 2 * 1024 * 1024);  // the kernel doubles it
  CHECK(rcvbuf_request(5) == 3);                               // rounded up, not down
  CHECK(rcvbuf_request(static_cast<std::size_t>(INT_MAX)) == INT_MAX / 2);
}

TEST_CASE("rcvbuf: without SO_RCVBUFFORCE the buffer stops at rmem_max, with a warning naming it") {
  const long rmem_max = read_rmem_max();
  REQUIRE(rmem_max > 0);
  const int s = socket(AF_INET, SOCK_DGRAM, 0);
  REQUIRE(s >= 0);
  RcvbufResult r;
  std::string err;
  // Within the cap: exactly what was asked (an even number of bytes).
  REQUIRE(size_receive_buffer(s, 65536, false, r, err));
  CHECK(r.achieved == 65536);
  CHECK(r.warning.empty());
  CHECK(r.frames() == 64);
  // Beyond it: 2 x rmem_max, and the warning says how many frames that holds.
  const std::size_t want = 4 * static_cast<std::size_t>(rmem_max);
  REQUIRE(size_receive_buffer(s, want, false, r, err));
  CHECK_FALSE(r.forced);
  CHECK(r.achieved == 2 * static_cast<std::size_t>(rmem_max));
  CHECK(r.rmem_max == rmem_max);
  CHECK(r.warning.find("net.core.rmem_max = " + std::to_string(rmem_max)) != std::string::npos);
  CHECK(r.warning.find(std::to_string(r.frames()) + " frames") != std::string::npos);
  ::close(s);
}

TEST_CASE("rcvbuf: SO_RCVBUFFORCE, where permitted, passes rmem_max") {
  const long rmem_max = read_rmem_max();
  REQUIRE(rmem_max > 0);
  const int s = socket(AF_INET, SOCK_DGRAM, 0);
  REQUIRE(s >= 0);
  // Whether this process may (CAP_NET_ADMIN), asked of the kernel directly.
  const int probe = 8 * 1024;
  const bool permitted = setsockopt(s, SOL_SOCKET, SO_RCVBUFFORCE, &probe, sizeof probe) == 0;
  const std::size_t want = 4 * static_cast<std::size_t>(rmem_max);
  RcvbufResult r;
  std::string err;
  REQUIRE(size_receive_buffer(s, want, true, r, err));
  CHECK(r.forced == permitted);
  if (permitted) {
    CHECK(r.achieved >= want);
    CHECK(r.warning.empty());
  } else {
    CHECK(r.achieved == 2 * static_cast<std::size_t>(rmem_max));
    CHECK_FALSE(r.warning.empty());
  }
  ::close(s);
}
