#include "qfusion/linux/live_loop.hpp"

#include <signal.h>
#include <sys/epoll.h>
#include <sys/resource.h>
#include <sys/signalfd.h>
#include <sys/timerfd.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <sstream>

#include <linux/can.h>

namespace qfusion::linux_backend {

namespace {

enum : std::uint64_t { kTagCan = 1, kTagGpio = 2, kTagTimer = 3, kTagSignal = 4 };

std::string syserr(const std::string& what) { return what + ": " + std::strerror(errno); }

std::int64_t cpu_ns() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

}  // namespace

void block_shutdown_signals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
}

LiveLoop::LiveLoop(const LiveConfig& cfg, const core::EngineConfig& engine_cfg)
    : cfg_(cfg),
      engine_cfg_(engine_cfg),
      clock_(cfg.clock),
      batch_stamps_(cfg.ids.classical_batch, protocol::classical_period_ns(engine_cfg.classical.rate_hz)) {}

LiveLoop::~LiveLoop() {
  rec_.stop();
  for (int fd : {ep_, timer_, sig_})
    if (fd >= 0) ::close(fd);
}

bool LiveLoop::setup(std::string& error) {
  const pipeline::PipelineConfig pc{cfg_.ids, cfg_.trigger, engine_cfg_, cfg_.decimation, cfg_.nav_every};
  pipe_ = std::make_unique<pipeline::Pipeline>(pc, mono_, *this, &rec_);
  rx_ = std::make_unique<CanRx[]>(kCanBatch);

  CanSocketConfig cc = cfg_.can;
  cc.rx_ids.clear();
  if (cfg_.kernel_filter) {
    cc.rx_ids.push_back(cfg_.ids.classical);
    if (cc.fd) cc.rx_ids.push_back(cfg_.ids.classical_batch);  // FD batch frames
    for (int ch = 0; ch < cfg_.readout_channels && ch < 2; ++ch) cc.rx_ids.push_back(cfg_.ids.readout[ch]);
    if (cfg_.ids.nav_reset_enabled) cc.rx_ids.push_back(cfg_.ids.nav_reset);
  }
  cc.accept_all = !cfg_.kernel_filter;  // the decoder then sees (and counts) unknown ids
  if (!can_.open(cc, error)) return false;
  if (cfg_.gpio_enabled && !gpio_.open(cfg_.gpio, error)) return false;

  ep_ = epoll_create1(EPOLL_CLOEXEC);
  if (ep_ < 0) {
    error = syserr("epoll_create1");
    return false;
  }
  timer_ = timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
  if (timer_ < 0) {
    error = syserr("timerfd_create");
    return false;
  }
  itimerspec its{};
  its.it_interval.tv_sec = static_cast<time_t>(cfg_.tick_ns / 1'000'000'000);  // 32-bit time_t on armhf
  its.it_interval.tv_nsec = static_cast<decltype(its.it_interval.tv_nsec)>(cfg_.tick_ns % 1'000'000'000);
  its.it_value = its.it_interval;
  if (timerfd_settime(timer_, 0, &its, nullptr) < 0) {
    error = syserr("timerfd_settime");
    return false;
  }
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  sig_ = signalfd(-1, &set, SFD_NONBLOCK | SFD_CLOEXEC);
  if (sig_ < 0) {
    error = syserr("signalfd");
    return false;
  }
  auto add = [&](int fd, std::uint64_t tag) {
    epoll_event ev{};
    ev.events = EPOLLIN;
    ev.data.u64 = tag;
    return epoll_ctl(ep_, EPOLL_CTL_ADD, fd, &ev) == 0;
  };
  if (!add(can_.fd(), kTagCan) || (cfg_.gpio_enabled && !add(gpio_.fd(), kTagGpio)) || !add(timer_, kTagTimer) ||
      !add(sig_, kTagSignal)) {
    error = syserr("epoll_ctl");
    return false;
  }

  if (!rec_.start(cfg_.record_dir, cfg_.can.interface, cfg_.record_outputs, error)) return false;

  clock_.init();
  rt_ = apply_rt(cfg_.rt);
  for (const auto& w : rt_.warnings) rec_.text("warning: %s; continuing", w.c_str());
  rec_.text("linux backend: %s (stamps: %s), %s; rt: mlock=%d fifo=%d cpu=%d",
            cfg_.can.interface.c_str(),
            can_.stamp_mode() == StampMode::Timestamping  ? "SO_TIMESTAMPING"
            : can_.stamp_mode() == StampMode::TimestampNs ? "SO_TIMESTAMPNS"
                                                          : "none (user time)",
            cfg_.gpio_enabled ? ("gpio " + gpio_.chip_name() + " (" + gpio_.chip_label() + ") line " +
                                 std::to_string(gpio_.offset()))
                                    .c_str()
                              : "no gpio",
            rt_.memory_locked ? 1 : 0, rt_.fifo ? 1 : 0, rt_.pinned ? cfg_.rt.cpu : -1);
  if (const RcvbufResult& rb = can_.rcvbuf(); rb.wanted > 0) {
    if (!rb.warning.empty()) {
      rec_.text("warning: can.rx_burst_frames = %zu: %s; continuing", cfg_.can.rx_burst_frames, rb.warning.c_str());
    } else {
      rec_.text("can: receive buffer %zu bytes (%zu frames, can.rx_burst_frames = %zu%s)", rb.achieved, rb.frames(),
                cfg_.can.rx_burst_frames, rb.forced ? ", SO_RCVBUFFORCE" : "");
    }
  }
  rec_.text("can: %s input; fused output every %u classical sample(s)",
            can_.fd_enabled() ? "CAN FD (CAN_RAW_FD_FRAMES) and classic" : "classic", pipe_->decimation());
  if (!pipe_->engine().configured()) rec_.text("warning: engine configuration invalid: every input is refused");
  return true;
}

int LiveLoop::run() {
  t_start_ = mono_now();
  last_input_ = t_start_;
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  minflt_start_ = ru.ru_minflt;
  majflt_start_ = ru.ru_majflt;
  cpu_start_ns_ = cpu_ns();
  epoll_event evs[8];
  while (!stop_) {
    const int timeout_ms = (cfg_.hold_ns > 0 && pipe_->buffered() > 0)
                               ? static_cast<int>(std::max<std::int64_t>(1, cfg_.hold_ns / 1'000'000))
                               : -1;
    const int n = epoll_wait(ep_, evs, 8, timeout_ms);
    if (n < 0) {
      if (errno == EINTR) continue;
      rec_.text("epoll_wait: %s", std::strerror(errno));
      break;
    }
    wakeups_++;
    bool can_ready = false, gpio_ready = false;
    for (int i = 0; i < n; ++i) {
      switch (evs[i].data.u64) {
        case kTagCan: can_ready = true; break;
        case kTagGpio:
          gpio_ready = true;
          if (evs[i].events & (EPOLLERR | EPOLLHUP)) {
            // The chip went away (e.g. driver unbound): stop watching the fd
            // instead of spinning on a level-triggered hang-up.
            epoll_ctl(ep_, EPOLL_CTL_DEL, gpio_.fd(), nullptr);
            gpio_lost_ = true;
            rec_.text("error: GPIO line event fd hung up; no more triggers");
          }
          break;
        case kTagTimer: {
          std::uint64_t exp = 0;
          while (::read(timer_, &exp, sizeof exp) == static_cast<ssize_t>(sizeof exp)) on_tick();
          break;
        }
        case kTagSignal: {
          signalfd_siginfo si{};
          while (::read(sig_, &si, sizeof si) == static_cast<ssize_t>(sizeof si)) {
            rec_.text("signal %u: shutting down", si.ssi_signo);
            stop_ = true;
          }
          break;
        }
        default: break;
      }
    }
    // Edges first: within one wakeup the assembler orders by time anyway.
    if (gpio_ready) on_gpio_ready();
    if (can_ready) on_can_ready();
    const std::int64_t now = mono_now();
    pipe_->release(now - cfg_.hold_ns);
    if (ckpt_ != nullptr) ckpt_->poll(pipe_->engine(), now);
  }
  // Clean shutdown: everything buffered, then the engine's pending shots.
  pipe_->finish();
  if (ckpt_ != nullptr) ckpt_->finish(pipe_->engine());
  rec_.text("stopped after %.3f s", static_cast<double>(mono_now() - t_start_) * 1e-9);
  rec_.stop();
  return 0;
}

void LiveLoop::on_gpio_ready() {
  // Every pending edge, however many: a full edge array is read again.
  for (;;) {
    const std::size_t n = gpio_.drain(edges_.data(), edges_.size());
    push_edges(n);
    if (n < edges_.size()) break;
  }
}

void LiveLoop::push_edges(std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    protocol::GpioEdge e{};
    e.t = edges_[i].t;
    e.line = gpio_.offset();
    e.type = protocol::EdgeType::Rising;
    e.src = hal::TimeSource::Kernel;
    protocol::set_chip(e, cfg_.gpio.chip.c_str());
    // Seq, glitch and missing-trigger rules: the assembler's (shared with replay).
    while (!pipe_->push_edge(e)) {
      assembler_full_++;
      pipe_->release(INT64_MAX);
    }
  }
}

void LiveLoop::on_can_ready() {
  for (;;) {
    const std::size_t n = can_.drain(rx_.get(), kCanBatch);
    max_batch_ = std::max<std::uint64_t>(max_batch_, n);
    for (std::size_t i = 0; i < n; ++i) {
      const CanRx& rx = rx_[i];
      if (rx.meta.have_ovfl) bus_.on_socket_overflow(rx.meta.ovfl);
      if (rx.id & CAN_ERR_FLAG) {
        bus_.on_error_frame(rx.id, rx.data);
        continue;
      }
      std::int64_t t = rx.mono_read;
      hal::TimeSource src = hal::TimeSource::User;
      if (cfg_.use_hw_stamps && rx.meta.have_hw && clock_.map(rx.meta.hw_ns, rx.mono_read, t)) {
        src = hal::TimeSource::Hardware;
        hw_stamps_++;
      } else if (rx.meta.have_sw && clock_.map(rx.meta.sw_ns, rx.mono_read, t)) {
        src = hal::TimeSource::Kernel;
        kernel_stamps_++;
      } else {
        t = rx.mono_read;
        user_stamps_++;
      }
      protocol::CanFrame f{};
      f.id = rx.id;
      f.dlc = rx.dlc;
      std::memcpy(f.data, rx.data, sizeof f.data);
      if (rx.fd)
        f.flags = static_cast<std::uint8_t>(protocol::kCanFdFdf |
                                            (rx.fd_flags & (protocol::kCanFdBrs | protocol::kCanFdEsi)));
      last_input_ = rx.mono_read;
      bool crc_ok = false;  // batch frames: the least-delayed timeline, the CRC checked once
      if (rx.fd) t = batch_stamps_.stamp(f, t, crc_ok);
      while (!pipe_->push_frame(f, t, src, crc_ok)) {
        assembler_full_++;
        pipe_->release(INT64_MAX);
      }
    }
    if (n < kCanBatch) break;
  }
  if (clock_.update_requested()) clock_.update();
}

void LiveLoop::transmit(const protocol::CanFrame& f) {
  if (protocol::is_fd(f)) {
    can_.send_fd(f.id, f.dlc, f.data, (f.flags & protocol::kCanFdBrs) != 0);
  } else {
    can_.send(f.id, f.dlc, f.data);
  }
}

void LiveLoop::fused_sent(const hal::FusedOutput&) {
  const std::int64_t rx_t = pipe_->processing_t();  // the classical frame's rx stamp
  if (rx_t >= 0) lat_.add(mono_now() - rx_t);
}

// The environment health flags (what a recording cannot derive); the output
// stage adds kDecodeRejects from the assembler.
std::uint16_t LiveLoop::environment_health() {
  namespace hf = protocol::health_flags;
  std::uint16_t h = 0;
  const std::uint8_t b = bus_.take_health();
  if (b & bus_health::kWarning) h |= hf::kCanErrorWarning;
  if (b & bus_health::kPassive) h |= hf::kCanErrorPassive;
  if (b & bus_health::kBusOff) h |= hf::kCanBusOff;
  if (b & bus_health::kRestarted) h |= hf::kCanRestarted;
  if ((b & bus_health::kRxOverflow) || bus_.socket_drops() != last_socket_drops_) h |= hf::kCanRxOverflow;
  last_socket_drops_ = bus_.socket_drops();
  if (gpio_.counters().full_reads != last_gpio_full_) h |= hf::kGpioOverflow;
  last_gpio_full_ = gpio_.counters().full_reads;
  if (clock_.stats().refused != last_refused_) h |= hf::kClockDegraded;
  last_refused_ = clock_.stats().refused;
  if (!rt_.warnings.empty()) h |= hf::kRealtimeDegraded;
  if (rec_.dropped() != last_log_dropped_) h |= hf::kLogOverflow;
  last_log_dropped_ = rec_.dropped();
  if (watchdog_flag_) h |= hf::kWatchdog;
  watchdog_flag_ = false;
  if (!pipe_->engine().configured()) h |= hf::kEngineUnconfigured;
  if (gpio_lost_) h |= hf::kGpioOverflow;  // edges are being lost for good
  return h;
}

void LiveLoop::shot_sent(const hal::ShotStatus& st) {
  if (cfg_.print_shots)
    rec_.text("shot %u %s fringe %d bias %.6e", st.seq, core::to_string(st.decision), st.fringe, st.bias);
}

void LiveLoop::on_tick() {
  ticks_++;
  const std::int64_t now = mono_now();
  clock_.update();
  if (now - last_input_ > cfg_.input_timeout_ns) watchdog_flag_ = true;
  if (cfg_.duration_s > 0.0 && static_cast<double>(now - t_start_) * 1e-9 >= cfg_.duration_s) stop_ = true;
}

LatencyStats LiveLoop::classical_latency() const {
  LatencyStats s;
  s.count = lat_.count();
  s.min_us = static_cast<double>(lat_.min()) * 1e-3;
  s.max_us = static_cast<double>(lat_.max()) * 1e-3;
  s.median_us = static_cast<double>(lat_.quantile(1, 2)) * 1e-3;
  s.p99_us = static_cast<double>(lat_.quantile(99, 100)) * 1e-3;
  s.mean_us = lat_.mean() * 1e-3;
  return s;
}

std::string LiveLoop::stats_text() const {
  std::ostringstream o;
  const auto& dc = pipe_->assembler().decode_counters();
  const auto& ec = pipe_->engine().counters();
  const auto& cc = can_.counters();
  const auto& tc = pipe_->assembler().trigger_counters();
  const auto& bc = bus_.counters();
  o << "backend linux\n";
  o << "wall_s " << static_cast<double>(mono_now() - t_start_) * 1e-9 << "\n";
  o << "cpu_s " << static_cast<double>(cpu_ns() - cpu_start_ns_) * 1e-9 << "\n";
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  o << "maxrss_kb " << ru.ru_maxrss << "\n";
  // Page faults since the loop started (each one a stall; with MCL_ONFAULT
  // the first use of a page not touched before).
  o << "page_faults_minor " << (ru.ru_minflt - minflt_start_) << "\npage_faults_major " << (ru.ru_majflt - majflt_start_)
    << "\n";
  o << "wakeups " << wakeups_ << "\nticks " << ticks_ << "\n";
  o << "can_rx_frames " << cc.rx_frames << "\ncan_rx_fd_frames " << cc.rx_fd_frames << "\ncan_rx_error_frames "
    << cc.rx_error_frames << "\ncan_rx_short " << cc.rx_short << "\ncan_fd " << (can_.fd_enabled() ? 1 : 0) << "\n";
  o << "can_rx_errors " << cc.rx_errors << "\ncan_rx_ctrunc " << cc.rx_ctrunc << "\n";
  o << "can_tx_frames " << cc.tx_frames << "\ncan_tx_dropped " << cc.tx_dropped << "\ncan_tx_errors " << cc.tx_errors
    << "\n";
  o << "can_max_batch " << max_batch_ << "\ncan_rx_batches " << cc.rx_batches << "\n";
  o << "can_rcvbuf_wanted_bytes " << can_.rcvbuf().wanted << "\ncan_rcvbuf_bytes " << can_.rcvbuf().achieved
    << "\ncan_rcvbuf_frames " << can_.rcvbuf().frames() << "\ncan_rcvbuf_forced " << can_.rcvbuf().forced << "\n";
  o << "socket_drops " << bus_.socket_drops() << "\n";
  o << "bus_state " << static_cast<int>(bus_.state()) << "\nbus_warnings " << bc.warnings << "\nbus_passives "
    << bc.passives << "\nbus_offs " << bc.bus_offs << "\nbus_restarts " << bc.restarts << "\n";
  o << "stamps_hw " << hw_stamps_ << "\nstamps_kernel " << kernel_stamps_ << "\nstamps_user " << user_stamps_ << "\n";
  o << "clock_offset_ns " << clock_.offset() << "\nclock_updates " << clock_.stats().updates << "\nclock_steps "
    << clock_.stats().steps << "\nclock_refused " << clock_.stats().refused << "\nclock_gap_ns "
    << clock_.stats().last_gap << "\n";
  o << "decode_frames " << dc.frames << "\ndecode_accepted " << dc.accepted << "\n";
  for (int r = 1; r < protocol::kRejectCount; ++r)
    o << "decode_reject_" << protocol::to_string(static_cast<protocol::Reject>(r)) << " " << dc.rejected[r] << "\n";
  o << "decode_classical_gaps " << dc.classical_gaps << "\ndecode_readout_gaps " << dc.readout_gaps << "\n";
  o << "gpio_lost " << gpio_lost_ << "\n";
  o << "gpio_events " << gpio_.counters().events << "\ngpio_full_reads " << gpio_.counters().full_reads << "\n";
  o << "trigger_edges " << tc.edges << "\ntrigger_accepted " << tc.accepted << "\ntrigger_glitches " << tc.glitches
    << "\ntrigger_missing " << tc.missing << "\ntrigger_backwards " << tc.backwards << "\ntrigger_falling "
    << tc.falling << "\ntrigger_readout_mismatches " << tc.readout_mismatches << "\ntrigger_resyncs " << tc.resyncs
    << "\ntrigger_readout_offset " << pipe_->assembler().readout_offset() << "\n";
  o << "assembler_full " << assembler_full_ << "\nassembler_overflows " << pipe_->assembler().overflows() << "\n";
  o << "engine_classical_accepted " << ec.classical_accepted << "\nengine_classical_seq_gaps " << ec.classical_seq_gaps
    << "\nengine_triggers_accepted " << ec.triggers_accepted << "\nengine_trigger_glitches " << ec.trigger_glitches
    << "\nengine_readouts_matched " << ec.readouts_matched << "\nengine_readouts_no_trigger "
    << ec.readouts_no_trigger << "\nengine_readouts_duplicate " << ec.readouts_duplicate << "\n";
  for (int d = 0; d < static_cast<int>(hal::ShotDecision::kCount); ++d)
    o << "shots_" << core::to_string(static_cast<hal::ShotDecision>(d)) << " " << ec.shots[d] << "\n";
  o << "output_decimation " << pipe_->decimation() << "\n";
  o << "batch_stamp_frames " << batch_stamps_.frames() << "\nbatch_stamp_adjusted " << batch_stamps_.adjusted()
    << "\nbatch_stamp_anchors " << batch_stamps_.anchors() << "\nbatch_stamp_max_shift_us "
    << static_cast<double>(batch_stamps_.max_shift_ns()) * 1e-3 << "\n";
  o << "fused_sent " << pipe_->fused_sent() << "\nstatus_sets_sent " << pipe_->status_sets_sent() << "\n"
    << pipeline::nav_stats_text(pipe_->nav_output(), dc, pipe_->engine().nav_resets());
  o << "bias " << pipe_->engine().filter().bias() << "\n";
  o << "log_dropped " << rec_.dropped() << "\nlog_written " << rec_.written() << "\n";
  const LatencyStats l = classical_latency();
  o << "latency_count " << l.count << "\nlatency_min_us " << l.min_us << "\nlatency_median_us " << l.median_us
    << "\nlatency_p99_us " << l.p99_us << "\nlatency_max_us " << l.max_us << "\n";
  o << "rt_mlock " << rt_.memory_locked << "\nrt_fifo " << rt_.fifo << "\nrt_pinned " << rt_.pinned << "\n";
  return o.str();
}

}  // namespace qfusion::linux_backend
