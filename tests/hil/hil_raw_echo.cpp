// qfusion-hil-raw-echo --config CFG: the raw reference for qfusiond's CPU
// and latency ratios (tests/hil/t70_cpu_ratio.sh). It does the same I/O as
// qfusiond on the same configuration and nothing else:
//
//   in   the same CAN socket (CanSocket: the interface, the kernel filter on
//        the classical, batch and readout ids, CAN FD as configured, error
//        frames and receive stamps as qfusiond asks for them), drained the
//        same way (CanSocket::drain until it returns less than a batch of 256,
//        LiveLoop's kCanBatch);
//        the same trigger line (GpioTrigger: rising-edge events, every
//        pending edge read on each wakeup); one epoll set with a signalfd
//        for SIGTERM; the same real-time set-up ([realtime]: SCHED_FIFO,
//        CPU pinning, mlockall, stack prefault);
//   out  one write() per frame qfusiond would transmit at that moment: a
//        fused frame (id can.ids.fused, classic, 8 bytes) when the input
//        completes a block of [output] decimation classical samples (a
//        classic frame is 1 sample, a batch frame byte 2 bits 0-3 samples),
//        and a status set (Encoder::kStatusFrames frames of can.ids.status)
//        per readout frame of channel 0 (one per shot).
//
// Not done (qfusiond's own work, which the ratios measure): decoding,
// CRC checks, stamp mapping, assembly, the engine, encoding, the recorder
// and checkpoint threads, the 1 s watchdog tick. The output frames carry
// the input frame's first 8 bytes, not a fused value.
#include <signal.h>
#include <sys/epoll.h>
#include <sys/signalfd.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>

#include "qfusion/config/daemon_config.hpp"
#include "qfusion/linux/can_socket.hpp"
#include "qfusion/linux/gpio_trigger.hpp"
#include "qfusion/linux/rt_setup.hpp"
#include "qfusion/protocol/can_codec.hpp"

namespace lb = qfusion::linux_backend;
namespace proto = qfusion::protocol;

namespace {

constexpr std::size_t kCanBatch = 256, kEdgeBatch = 64;  // LiveLoop's
constexpr std::uint64_t kTagCan = 1, kTagGpio = 2, kTagSignal = 3;

struct Counts {
  std::uint64_t wakeups = 0, rx = 0, edges = 0, fused = 0, status = 0;
};

// Samples a frame carries (0: not a classical frame).
unsigned samples_in(const lb::CanRx& rx, const proto::FrameIds& ids) {
  if (rx.id == ids.classical) return 1;
  if (rx.id == ids.classical_batch && rx.dlc > 2) return rx.data[2] & 0x0Fu;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3 || std::string(argv[1]) != "--config") {
    std::fprintf(stderr, "usage: qfusion-hil-raw-echo --config CFG\n");
    return 2;
  }
  qfusion::config::DaemonConfig cfg;
  const auto cr = qfusion::config::load_config_file(argv[2], cfg);
  if (!cr.ok) {
    std::fprintf(stderr, "hil-raw-echo: invalid configuration:\n%s\n", cr.message().c_str());
    return 2;
  }
  const proto::FrameIds& ids = cfg.can.ids;
  // qfusiond's socket (LiveLoop::open with kernel_filter on).
  lb::CanSocketConfig cc;
  cc.interface = cfg.can.interface;
  cc.fd = cfg.can.fd;
  cc.rx_ids.push_back(ids.classical);
  if (cc.fd) cc.rx_ids.push_back(ids.classical_batch);
  for (int ch = 0; ch < cfg.engine.atom.channels && ch < 2; ++ch) cc.rx_ids.push_back(ids.readout[ch]);
  std::string err;
  lb::CanSocket can;
  if (!can.open(cc, err)) {
    std::fprintf(stderr, "hil-raw-echo: %s\n", err.c_str());
    return 1;
  }
  lb::GpioConfig gc;
  gc.chip = cfg.gpio.chip;
  gc.line = cfg.gpio.line_name.empty() ? std::to_string(cfg.gpio.line_offset) : cfg.gpio.line_name;
  gc.consumer = "qfusion-hil-raw-echo";
  lb::GpioTrigger gpio;
  if (cfg.gpio.enabled && !gpio.open(gc, err)) {
    std::fprintf(stderr, "hil-raw-echo: %s\n", err.c_str());
    return 1;
  }
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  sigprocmask(SIG_BLOCK, &set, nullptr);
  const int sig = signalfd(-1, &set, SFD_NONBLOCK | SFD_CLOEXEC);
  const int ep = epoll_create1(EPOLL_CLOEXEC);
  auto add = [&](int fd, std::uint64_t tag) {
    epoll_event ev{};
    ev.events = EPOLLIN;
    ev.data.u64 = tag;
    return epoll_ctl(ep, EPOLL_CTL_ADD, fd, &ev) == 0;
  };
  if (sig < 0 || ep < 0 || !add(can.fd(), kTagCan) || (cfg.gpio.enabled && !add(gpio.fd(), kTagGpio)) ||
      !add(sig, kTagSignal)) {
    std::fprintf(stderr, "hil-raw-echo: epoll/signalfd set-up: %s\n", std::strerror(errno));
    return 1;
  }
  lb::RtConfig rt;
  rt.lock_memory = cfg.realtime.mlockall;
  rt.fifo_priority = cfg.realtime.sched_fifo_priority;
  rt.cpu = cfg.realtime.cpu;
  rt.stack_prefault = static_cast<std::size_t>(cfg.realtime.prefault_stack_kb) * 1024;
  for (const auto& w : lb::apply_rt(rt).warnings) std::fprintf(stderr, "hil-raw-echo: warning: %s\n", w.c_str());

  static lb::CanRx rx[kCanBatch];  // static: not on the prefaulted stack
  lb::GpioEdge edges[kEdgeBatch];
  const unsigned decim = static_cast<unsigned>(cfg.output.decimation);
  unsigned pending = 0;  // classical samples since the last fused frame
  Counts n;
  bool stop = false;
  epoll_event evs[8];
  while (!stop) {
    const int k = epoll_wait(ep, evs, 8, -1);
    if (k < 0) {
      if (errno == EINTR) continue;
      std::fprintf(stderr, "hil-raw-echo: epoll_wait: %s\n", std::strerror(errno));
      return 1;
    }
    n.wakeups++;
    bool can_ready = false, gpio_ready = false;
    for (int i = 0; i < k; ++i) {
      if (evs[i].data.u64 == kTagCan) can_ready = true;
      if (evs[i].data.u64 == kTagGpio) gpio_ready = true;
      if (evs[i].data.u64 == kTagSignal) {
        signalfd_siginfo si{};
        while (::read(sig, &si, sizeof si) == static_cast<ssize_t>(sizeof si)) stop = true;
      }
    }
    if (gpio_ready) n.edges += gpio.drain(edges, kEdgeBatch);
    if (!can_ready) continue;
    for (;;) {
      const std::size_t m = can.drain(rx, kCanBatch);
      n.rx += m;
      for (std::size_t i = 0; i < m; ++i) {
        pending += samples_in(rx[i], ids);
        while (decim > 0 && pending >= decim) {
          pending -= decim;
          can.send(ids.fused, 8, rx[i].data);
          n.fused++;
        }
        if (rx[i].id == ids.readout[0]) {
          for (int f = 0; f < proto::Encoder::kStatusFrames; ++f) can.send(ids.status, 8, rx[i].data);
          n.status++;
        }
      }
      if (m < kCanBatch) break;
    }
  }
  std::fprintf(stderr,
               "hil-raw-echo: %llu wakeups, %llu frames in, %llu edges, %llu fused frames and %llu status sets out\n",
               static_cast<unsigned long long>(n.wakeups), static_cast<unsigned long long>(n.rx), static_cast<unsigned long long>(n.edges),
               static_cast<unsigned long long>(n.fused), static_cast<unsigned long long>(n.status));
  return 0;
}
