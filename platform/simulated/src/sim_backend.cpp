#include "qfusion/simulated/sim_backend.hpp"

#include <sys/stat.h>
#include <time.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <utility>

#include "qfusion/config/sim_scenario.hpp"
#include "qfusion/protocol/nav_codec.hpp"
#include "qfusion/protocol/wire_feed.hpp"
#include "qfusion/sim/scenario.hpp"

namespace qfusion::simulated {

namespace {

std::int64_t read_ns(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// Sleeps until CLOCK_MONOTONIC reaches at (pacing).
void sleep_until(std::int64_t at) {
  timespec ts{static_cast<time_t>(at / 1'000'000'000),  // 32-bit time_t on armhf
              static_cast<decltype(ts.tv_nsec)>(at % 1'000'000'000)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

bool mkdir_p(const std::string& d, std::string& err) {
  if (::mkdir(d.c_str(), 0755) < 0 && errno != EEXIST) {
    err = std::strerror(errno);
    return false;
  }
  return true;
}

pipeline::PipelineConfig pipeline_config(const config::DaemonConfig& c) {
  pipeline::PipelineConfig p{c.can.ids, c.trigger(), c.engine};
  p.decimation = static_cast<std::uint32_t>(c.output.decimation);
  p.nav_every = protocol::nav_every(c.engine.classical.rate_hz, c.output.navigation_rate_hz);
  return p;
}

}  // namespace

SimBackend::SimBackend(const config::DaemonConfig& cfg, Print print, std::string program)
    : cfg_(cfg),
      print_(print),
      prog_(std::move(program)),
      pipe_(pipeline_config(cfg), clock_, *this, this),
      enc_(cfg.can.ids) {}

bool SimBackend::open_recording() {
  if (!cfg_.recording.enabled) return true;
  const std::string d = cfg_.recording.dir;
  std::string err;
  if (mkdir_p(d, err) &&
      !writer_.open(d + "/can.log", d + "/gpio.log", cfg_.recording.outputs ? d + "/out.log" : "", "sim0", err)) {
    std::fprintf(stderr, "%s: --record %s: %s\n", prog_.c_str(), d.c_str(), err.c_str());
    return false;
  }
  if (!err.empty()) {
    std::fprintf(stderr, "%s: --record %s: %s\n", prog_.c_str(), d.c_str(), err.c_str());
    return false;
  }
  recording_ = true;
  return true;
}

int SimBackend::run(RunControl& control) {
  sim::ScenarioConfig sc;
  std::string serr;
  if (!config::scenario_config(cfg_, sc, serr)) {
    std::fprintf(stderr, "%s: %s\n", prog_.c_str(), serr.c_str());
    return kRunBadConfig;
  }
  sim::Scenario scenario(sc);
  core::Engine& engine = pipe_.engine();
  if (!engine.configured()) {
    const core::ConfigError e = core::validate(cfg_.engine);
    std::fprintf(stderr, "%s: %s = %g: %s\n", prog_.c_str(), config::engine_key(e.field).c_str(), e.value, e.rule);
    return kRunBadConfig;
  }
  control.start(engine);
  if (!open_recording()) return kRunFailed;
  const double pacing = cfg_.sim.pacing;
  std::fprintf(stderr, "%s: sim backend, %g s scenario (seed %llu), %s\n", prog_.c_str(), sc.duration_s,
               static_cast<unsigned long long>(sc.seed),
               pacing > 0 ? (pacing == 1.0 ? "real time" : "paced") : "as fast as possible");
  const std::int64_t t0 = read_ns(CLOCK_MONOTONIC);
  const std::int64_t cpu0 = read_ns(CLOCK_PROCESS_CPUTIME_ID);
  clock_.reset(0);
  hal::InputEvent ev;
  std::uint64_t n = 0;
  bool stopped = false;
  while (scenario.next(ev)) {
    // Simulated time jumps to the event; wall time follows it when paced.
    const hal::TimeNs t = clock_.advance_to(hal::event_time(ev));
    if (pacing > 0) sleep_until(t0 + static_cast<std::int64_t>(static_cast<double>(t - scenario.t_start()) / pacing));
    // Checkpoints and signals every 64 events as fast as possible, every event when paced.
    if ((n & 63) == 0 || pacing > 0) control.poll(engine);
    if (((++n & 63) == 0 || pacing > 0) && control.stop_requested()) {
      stopped = true;
      break;
    }
    feed(ev);
  }
  pipe_.finish();
  control.finish(engine);
  if (recording_) {
    std::string err;
    if (!writer_.close(err)) std::fprintf(stderr, "%s: recording: %s\n", prog_.c_str(), err.c_str());
  }
  const auto& c = engine.counters();
  const auto accepted = static_cast<unsigned long long>(c.shot_count(hal::ShotDecision::Accepted));
  const double bias_true = scenario.classical_sensor().bias();
  std::fprintf(stdout,
               "summary: %s after %.1f s simulated: %llu fused outputs, %llu shots (%llu accepted), "
               "bias %.6e m/s^2 (truth %.6e), sigma %.2e\n",
               stopped ? "stopped" : "done", static_cast<double>(clock_.now() - scenario.t_start()) * 1e-9,
               static_cast<unsigned long long>(pipe_.fused_sent()), static_cast<unsigned long long>(c.shots_total()),
               accepted, engine.filter().bias(), bias_true, std::sqrt(engine.filter().bias_variance()));
  std::fflush(stdout);
  const auto& tc = pipe_.assembler().trigger_counters();
  stats_ = "backend sim\nwall_s " + std::to_string(static_cast<double>(read_ns(CLOCK_MONOTONIC) - t0) * 1e-9) +
           "\ncpu_s " + std::to_string(static_cast<double>(read_ns(CLOCK_PROCESS_CPUTIME_ID) - cpu0) * 1e-9) +
           "\nfused_sent " + std::to_string(pipe_.fused_sent()) + "\nstatus_sets_sent " +
           std::to_string(pipe_.status_sets_sent()) + "\nshots_Accepted " + std::to_string(accepted) + "\nbias " +
           std::to_string(engine.filter().bias()) + "\nbias_truth " + std::to_string(bias_true) +
           "\ntrigger_readout_mismatches " + std::to_string(tc.readout_mismatches) + "\ntrigger_resyncs " +
           std::to_string(tc.resyncs) + "\n";
  return kRunOk;
}

// One scenario event as the wire carries it, received at the virtual time.
void SimBackend::feed(const hal::InputEvent& ev) {
  protocol::WireItem w =
      protocol::to_wire(ev, enc_, "sim", static_cast<std::uint32_t>(cfg_.gpio.line_offset));
  if (w.is_edge) {
    w.edge.src = hal::TimeSource::Simulated;
    pipe_.process_edge(w.edge);
  } else {
    pipe_.process_frame(w.frame, clock_.now(), hal::TimeSource::Simulated);
  }
}

void SimBackend::fused_sent(const hal::FusedOutput& o) {
  if (print_ == Print::All)
    std::fprintf(stdout, "fused t=%.6f accel=%.6e sigma=%.2e bias=%.6e v=%.6e p=%.6e flags=0x%02x\n",
                 static_cast<double>(o.t) * 1e-9, o.accel, o.accel_sigma, o.bias, o.velocity, o.position, o.flags);
}

void SimBackend::shot_sent(const hal::ShotStatus& st) {
  if (print_ != Print::None)
    std::fprintf(stdout, "shot %4u t=%.3f %-20s fringe %6d p_wrong %.1e bias %.6e +- %.1e\n", st.seq,
                 static_cast<double>(st.t_trigger) * 1e-9, core::to_string(st.decision), st.fringe, st.p_wrong,
                 st.bias, st.bias_sigma);
}

void SimBackend::item(const protocol::AssembledItem& it) {
  if (recording_) writer_.item(it);
}
void SimBackend::output(hal::TimeNs t, const protocol::CanFrame& f) {
  if (recording_) writer_.output(t, f);
}
void SimBackend::health(hal::TimeNs t, std::uint16_t flags, std::uint64_t frames_before) {
  if (recording_) writer_.health(t, flags, frames_before);
}

}  // namespace qfusion::simulated
