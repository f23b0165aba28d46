// Layouts that differ between the ARM ABIs and that qfusion depends on
// (issue 5). Built with the project's own flags, so a -D_TIME_BITS=64 sneaking
// into the armhf build (which would no longer match Debian 12's libgpiod, built
// with the 32-bit time_t of bookworm armhf) fails here.
#include <gpiod.h>
#include <linux/errqueue.h>
#include <linux/net_tstamp.h>
#include <linux/time_types.h>
#include <sys/socket.h>
#include <time.h>

#include <catch2/catch.hpp>
#include <cstddef>
#include <cstring>

#include "qfusion/linux/rx_meta.hpp"

#if defined(__aarch64__)
static_assert(sizeof(time_t) == 8, "aarch64: 64-bit time_t");
#elif defined(__arm__)
static_assert(sizeof(time_t) == 4,
              "armhf on Debian 12: 32-bit time_t, as libgpiod 1.6 was built; do not set _TIME_BITS=64");
#endif
// libgpiod v1: struct gpiod_line_event { struct timespec ts; int event_type; }
static_assert(offsetof(gpiod_line_event, ts) == 0);
static_assert(offsetof(gpiod_line_event, event_type) == sizeof(timespec));
// SO_TIMESTAMPING_NEW carries 64-bit seconds and nanoseconds on every ABI.
static_assert(sizeof(__kernel_timespec) == 16);

TEST_CASE("cross abi: timespec and gpiod_line_event sizes of this target") {
#if defined(__arm__)
  CHECK(sizeof(timespec) == 8);
  CHECK(sizeof(gpiod_line_event) == 12);
#else
  CHECK(sizeof(timespec) == 16);
  CHECK(sizeof(gpiod_line_event) == 24);
#endif
  CHECK(sizeof(scm_timestamping) == 3 * sizeof(timespec));
}

TEST_CASE("cross abi: _OLD and _NEW stamps of the same instant parse to the same ns") {
  // The same stamp in both layouts the kernel may send this ABI.
  const std::int64_t sec = 1700000000, nsec = 987654321;
  alignas(cmsghdr) unsigned char a[CMSG_SPACE(sizeof(scm_timestamping))] = {};
  alignas(cmsghdr) unsigned char b[CMSG_SPACE(3 * sizeof(__kernel_timespec))] = {};
  timespec old3[3]{};
  old3[0].tv_sec = static_cast<time_t>(sec);
  old3[0].tv_nsec = nsec;
  __kernel_timespec new3[3]{};
  new3[0].tv_sec = sec;
  new3[0].tv_nsec = nsec;
  auto fill = [](unsigned char* buf, int type, const void* data, std::size_t len, msghdr& m) {
    auto* c = static_cast<cmsghdr*>(static_cast<void*>(buf));  // buf is aligned for cmsghdr
    c->cmsg_level = SOL_SOCKET;
    c->cmsg_type = type;
    c->cmsg_len = CMSG_LEN(len);
    std::memcpy(CMSG_DATA(c), data, len);
    m = msghdr{};
    m.msg_control = buf;
    m.msg_controllen = CMSG_SPACE(len);
  };
  msghdr ma{}, mb{};
  fill(a, SO_TIMESTAMPING_OLD, old3, sizeof old3, ma);
  fill(b, SO_TIMESTAMPING_NEW, new3, sizeof new3, mb);
  const auto ra = qfusion::linux_backend::parse_rx_meta(ma);
  const auto rb = qfusion::linux_backend::parse_rx_meta(mb);
  REQUIRE(ra.have_sw);
  REQUIRE(rb.have_sw);
  CHECK(ra.sw_ns == sec * 1000000000 + nsec);
  CHECK(rb.sw_ns == ra.sw_ns);
  CHECK_FALSE(ra.have_hw);
  CHECK(ra.unknown == 0);
  CHECK(rb.unknown == 0);
}
