// qfusion-hil-echo: the raw vcan reference for the latency measurement.
//   server IF REQ REPLY [--fifo P]   every REQ frame is written back as REPLY
//                                    (one recvmsg, one write: the least a
//                                    daemon can do), until SIGTERM
//   client IF REQ COUNT RATE         COUNT REQ frames at RATE Hz
// The latency is read from a candump capture (same method as for qfusiond):
// t(REPLY) - t(REQ), both kernel receive stamps of the capturing socket.
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <time.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "qfusion/linux/can_socket.hpp"
#include "qfusion/linux/clock_map.hpp"

namespace lb = qfusion::linux_backend;

namespace {
volatile sig_atomic_t g_stop = 0;
void on_term(int) { g_stop = 1; }
}  // namespace

int main(int argc, char** argv) {
  if (argc < 5) {
    std::fprintf(stderr, "usage: qfusion-hil-echo server IF REQ REPLY [--fifo P] | client IF REQ COUNT RATE\n");
    return 2;
  }
  const std::string mode = argv[1];
  lb::CanSocketConfig cc;
  cc.interface = argv[2];
  cc.error_frames = false;
  const auto req = static_cast<std::uint32_t>(std::strtoul(argv[3], nullptr, 0));
  std::string err;
  lb::CanSocket s;
  if (mode == "server") {
    const auto rep = static_cast<std::uint32_t>(std::strtoul(argv[4], nullptr, 0));
    cc.rx_ids = {req};
    if (!s.open(cc, err)) {
      std::fprintf(stderr, "hil-echo: %s\n", err.c_str());
      return 1;
    }
    if (argc >= 7 && std::string(argv[5]) == "--fifo") {
      sched_param sp{};
      sp.sched_priority = std::atoi(argv[6]);
      if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) std::fprintf(stderr, "hil-echo: no SCHED_FIFO\n");
    }
    signal(SIGTERM, on_term);
    lb::CanRx rx[16];
    std::uint64_t n = 0;
    while (!g_stop) {
      pollfd p{s.fd(), POLLIN, 0};
      if (poll(&p, 1, 200) <= 0) continue;
      const std::size_t k = s.drain(rx, 16);
      for (std::size_t i = 0; i < k; ++i) {
        s.send(rep, rx[i].dlc, rx[i].data);
        n++;
      }
    }
    std::fprintf(stderr, "hil-echo: echoed %llu frames\n", static_cast<unsigned long long>(n));
    return 0;
  }
  if (argc < 6) return 2;
  const long count = std::atol(argv[4]);
  const double rate = std::atof(argv[5]);
  if (!s.open(cc, err)) {
    std::fprintf(stderr, "hil-echo: %s\n", err.c_str());
    return 1;
  }
  const lb::Ns period = static_cast<lb::Ns>(1e9 / rate);
  lb::Ns t = lb::mono_now() + period;
  std::uint8_t data[8] = {};
  for (long i = 0; i < count; ++i) {
    timespec ts{static_cast<time_t>(t / 1'000'000'000), static_cast<decltype(ts.tv_nsec)>(t % 1'000'000'000)};
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    std::memcpy(data, &i, sizeof i);
    s.send(req, 8, data);
    t += period;
  }
  return 0;
}
