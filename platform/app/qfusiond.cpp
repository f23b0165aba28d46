// qfusiond: the qfusion daemon.
//
//   qfusiond --config FILE [--backend linux|sim] [--record DIR] [--duration S]
//            [--stats FILE] [--pacing X] [--print shots|none|all] [--version]
//            [--user NAME] [--allow-root]
//   qfusiond --check-checkpoint FILE [--config FILE]
//
// linux: SocketCAN + libgpiod + epoll real-time loop (platform/linux,
//        docs/linux-backend.md), outputs as CAN frames.
// sim:   (the default when the configuration names no hardware) a
//        sim::Scenario from [sim] through the same pipeline (platform/simulated,
//        docs/linux-backend.md), paced or as fast as possible; outputs printed
//        and, with --record, recorded like a live session.
// SIGINT / SIGTERM stop either backend cleanly (pending shots are flushed,
// the recording is closed, a last checkpoint is written). With a state
// directory the engine resumes from DIR/checkpoint (docs/checkpoints.md).
// Before any device or file is opened the process drops every capability it
// does not need and may switch user (docs/linux-backend.md, "Least
// privilege"). Exit codes: 0 ok, 1 run-time failure (or --check-checkpoint:
// not a valid checkpoint), 2 bad arguments or configuration (also: --config
// not a regular file, --duration negative or not finite, a --stats path that
// cannot be written, all refused before the run).
#include <malloc.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/signalfd.h>
#include <sys/stat.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <memory>
#include <string>

#include "load_config.hpp"
#include "qfusion/config/daemon_config.hpp"
#include "qfusion/core/engine.hpp"
#include "qfusion/linux/checkpoint_file.hpp"
#include "qfusion/linux/checkpointer.hpp"
#include "qfusion/linux/clock_map.hpp"
#include "qfusion/linux/live_loop.hpp"
#include "qfusion/linux/path_policy.hpp"
#include "qfusion/linux/privileges.hpp"
#include "qfusion/protocol/nav_codec.hpp"
#include "qfusion/simulated/sim_backend.hpp"

#ifndef QFUSION_VERSION
#define QFUSION_VERSION "0.0.0"
#endif

namespace {

using namespace qfusion;
namespace lb = qfusion::linux_backend;

constexpr int kExitRuntime = 1;
constexpr int kExitUsage = 2;

lb::LiveConfig live_config(const config::DaemonConfig& c) {
  lb::LiveConfig l;
  l.can.interface = c.can.interface;
  l.kernel_filter = c.can.kernel_filter;
  l.use_hw_stamps = c.can.hw_timestamps;
  l.can.fd = c.can.fd;
  l.decimation = static_cast<std::uint32_t>(c.output.decimation);
  l.nav_every = protocol::nav_every(c.engine.classical.rate_hz, c.output.navigation_rate_hz);
  l.ids = c.can.ids;
  l.readout_channels = c.engine.atom.channels;
  l.gpio_enabled = c.gpio.enabled;
  l.gpio.chip = c.gpio.chip;
  l.gpio.line = c.gpio.line_name.empty() ? std::to_string(c.gpio.line_offset) : c.gpio.line_name;
  l.trigger = c.trigger();
  l.rt.lock_memory = c.realtime.mlockall;
  l.rt.lock_on_fault = c.realtime.mlock_on_fault;
  l.can.rx_burst_frames = static_cast<std::size_t>(c.can.rx_burst_frames);
  l.rt.fifo_priority = c.realtime.sched_fifo_priority;
  l.rt.cpu = c.realtime.cpu;
  l.rt.stack_prefault = static_cast<std::size_t>(c.realtime.prefault_stack_kb) * 1024;
  l.hold_ns = static_cast<std::int64_t>(std::llround(c.loop.hold_s * 1e9));
  l.tick_ns = static_cast<std::int64_t>(std::llround(c.loop.tick_s * 1e9));
  l.input_timeout_ns = static_cast<std::int64_t>(std::llround(c.loop.input_timeout_s * 1e9));
  l.duration_s = c.loop.duration_s;
  if (c.recording.enabled) l.record_dir = c.recording.dir;
  l.record_outputs = c.recording.outputs;
  return l;
}

// --stats FILE: opened (created, truncated) at start, so a path that cannot
// be written is refused before the run rather than noticed after it.
class StatsFile {
 public:
  StatsFile() = default;
  StatsFile(const StatsFile&) = delete;
  StatsFile& operator=(const StatsFile&) = delete;
  ~StatsFile() {
    if (f_ != nullptr) std::fclose(f_);
  }
  bool open(const std::string& path, std::string& err) {
    path_ = path;
    if (path.empty()) return true;
    f_ = std::fopen(path.c_str(), "w");
    if (f_ == nullptr) err = "cannot write --stats " + path + ": " + std::strerror(errno);
    return f_ != nullptr;
  }
  // Writes the counters; false (with a message on stderr) on a write error.
  bool write(const std::string& text) {
    if (f_ == nullptr) return true;
    const bool ok = std::fwrite(text.data(), 1, text.size(), f_) == text.size();
    const bool closed = std::fclose(f_) == 0;
    f_ = nullptr;
    if (!ok || !closed) std::fprintf(stderr, "qfusiond: cannot write --stats %s: %s\n", path_.c_str(), std::strerror(errno));
    return ok && closed;
  }

 private:
  std::string path_;
  std::FILE* f_ = nullptr;
};

// What the daemon lends the simulated backend's run: the checkpointer and
// the SIGINT / SIGTERM signalfd.
class SimRunControl final : public simulated::RunControl {
 public:
  SimRunControl(lb::Checkpointer* ckpt, int sig_fd) : ckpt_(ckpt), sig_fd_(sig_fd) {}
  void start(core::Engine& engine) override {
    if (ckpt_ != nullptr) std::fprintf(stderr, "qfusiond: %s\n", ckpt_->resume(engine).c_str());
  }
  void poll(const core::Engine& engine) override {
    if (ckpt_ != nullptr) ckpt_->poll(engine, lb::mono_now());
  }
  bool stop_requested() override {
    signalfd_siginfo si{};
    if (::read(sig_fd_, &si, sizeof si) != static_cast<ssize_t>(sizeof si)) return false;
    std::fprintf(stderr, "qfusiond: signal %u: shutting down\n", si.ssi_signo);
    return true;
  }
  void finish(const core::Engine& engine) override {
    if (ckpt_ != nullptr) ckpt_->finish(engine);
  }

 private:
  lb::Checkpointer* ckpt_;
  int sig_fd_;
};

int run_sim(const config::DaemonConfig& cfg, simulated::Print print, StatsFile& stats_file, lb::Checkpointer* ckpt) {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  const int sfd = signalfd(-1, &set, SFD_NONBLOCK | SFD_CLOEXEC);
  if (sfd < 0) {
    std::fprintf(stderr, "qfusiond: signalfd: %s\n", std::strerror(errno));
    return kExitRuntime;
  }
  SimRunControl control(ckpt, sfd);
  simulated::SimBackend sim(cfg, print, "qfusiond");
  int rc = sim.run(control);
  ::close(sfd);
  if (rc == simulated::kRunOk && !stats_file.write(sim.stats_text())) rc = kExitRuntime;
  return rc;
}

int run_linux(const config::DaemonConfig& cfg, StatsFile& stats_file, lb::Checkpointer* ckpt) {
  lb::LiveLoop loop(live_config(cfg), cfg.engine);
  std::string err;
  if (!loop.setup(err)) {
    std::fprintf(stderr, "qfusiond: %s\n", err.c_str());
    return kExitRuntime;
  }
  if (ckpt != nullptr) {
    std::fprintf(stderr, "qfusiond: %s\n", ckpt->resume(loop.engine()).c_str());
    loop.attach_checkpointer(ckpt);
  }
  const int rc = loop.run();
  if (!stats_file.write(loop.stats_text())) return kExitRuntime;
  const lb::LatencyStats l = loop.classical_latency();
  std::fprintf(stderr, "qfusiond: rx->fused tx latency: median %.1f us, p99 %.1f us, max %.1f us (%llu samples)\n",
               l.median_us, l.p99_us, l.max_us, static_cast<unsigned long long>(l.count));
  return rc;
}

// qfusiond --check-checkpoint FILE: the contents, and whether it would be resumed.
int check_checkpoint(const std::string& path, const config::DaemonConfig* cfg, double max_age_s) {
  const lb::LoadedCheckpoint l = lb::read_checkpoint_file(path);
  if (l.result != lb::LoadedCheckpoint::Result::Ok) {
    std::printf("valid no\nreason %s\n", l.error.c_str());
    return kExitRuntime;
  }
  std::printf("%s", lb::describe(l.snap).c_str());
  const double age = static_cast<double>(lb::wall_now_ns() - l.snap.wall_ns) * 1e-9;
  std::printf("age_s %.3f\n", age);
  if (cfg == nullptr) {
    std::printf("valid yes\ncompatible unchecked (no --config)\n");
    return 0;
  }
  const lb::ResumeDecision d = lb::decide_resume(l, path, cfg->engine, lb::wall_now_ns(), max_age_s);
  std::printf("valid %s\n%s\n", d.resume ? "yes" : "no", d.message.c_str());
  return d.resume ? 0 : kExitRuntime;
}

std::string env(const char* name) {
  const char* v = std::getenv(name);
  return v ? v : "";
}

std::string first_entry(const std::string& list) { return list.substr(0, list.find(':')); }

// The write policy of docs/linux-backend.md "Least privilege": every path
// qfusiond writes must resolve inside a state or log directory.
bool check_write_paths(const config::DaemonConfig& cfg, const std::string& state_dir, const std::string& stats_path,
                       std::string& note, std::string& error) {
  lb::WritePolicy policy;
  if (!policy.add_root("paths.state_dir", cfg.paths.state_dir, error) ||
      !policy.add_root("paths.log_dir", cfg.paths.log_dir, error) ||
      !policy.add_root_list("$STATE_DIRECTORY", env("STATE_DIRECTORY"), error) ||
      !policy.add_root_list("$LOGS_DIRECTORY", env("LOGS_DIRECTORY"), error))
    return false;
  if (cfg.recording.enabled && !policy.check("recording.dir (or --record)", cfg.recording.dir, error)) return false;
  if (!stats_path.empty() && !policy.check("--stats", stats_path, error)) return false;
  if (!state_dir.empty() && !policy.check("the checkpoint", lb::checkpoint_path(state_dir), error)) return false;
  note = "writes: " + policy.describe();
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  // One malloc arena for every thread: the helper threads allocate little
  // (stdio buffers, the checkpoint writer's paths) and a per-thread arena
  // costs 132 KiB resident each under mlockall (docs/linux-backend.md, "Footprint").
  mallopt(M_ARENA_MAX, 1);
  CLI::App app{"qfusiond: classical + atom-interferometer accelerometer fusion daemon"};
  std::string config_path, backend, record_dir, stats_path, print = "shots";
  double duration = 0.0, pacing = -1.0;
  bool version = false, allow_root = false;
  std::string user, check_path;
  app.add_option("--config", config_path, "TOML configuration (platform/examples/qfusiond.toml documents every key)")
      ->check(CLI::ExistingFile);
  app.add_option("--backend", backend, "linux or sim (default: the config's backend, sim without hardware)")
      ->check(CLI::IsMember({"linux", "sim"}));
  app.add_option("--record", record_dir, "Record the session into DIR (can.log, gpio.log, out.log)");
  CLI::Option* duration_opt =
      app.add_option("--duration", duration, "Stop after S seconds (sim: simulated duration); 0: linux until stopped, sim as configured");
  app.add_option("--pacing", pacing, "sim: 1 real time, 2 twice as fast, 0 as fast as possible");
  app.add_option("--stats", stats_path, "Write counters and measurements to FILE at exit (key value lines)");
  app.add_option("--print", print, "sim: what to print: shots, all (every fused output), none")
      ->check(CLI::IsMember({"shots", "all", "none"}));
  app.add_flag("--version", version, "Print the version and exit");
  app.add_option("--user", user, "Started as root: switch to this user, keeping only the needed capabilities");
  app.add_flag("--allow-root", allow_root, "Allow the linux backend to stay uid 0 (capabilities are still dropped)");
  app.add_option("--check-checkpoint", check_path,
                 "Print a checkpoint file and whether it would be resumed (with --config: compatibility, age); "
                 "exit 0 if so, 1 if not");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : kExitUsage;  // CLI11's own codes are not ours
  }
  if (version) {
    std::printf("qfusiond %s\n", QFUSION_VERSION);
    return 0;
  }

  config::DaemonConfig cfg;
  if (!app::load_config_or_report("qfusiond", config_path, cfg)) return kExitUsage;
  if (!backend.empty()) cfg.backend = backend == "linux" ? config::Backend::Linux : config::Backend::Sim;
  if (!record_dir.empty()) {
    cfg.recording.enabled = true;
    cfg.recording.dir = record_dir;
  }
  if (duration_opt->count() > 0) {
    if (!(std::isfinite(duration) && duration >= 0.0 && duration <= 1e8)) {
      std::fprintf(stderr, "qfusiond: --duration %g: must be 0 (as configured) .. 1e8 s\n", duration);
      return kExitUsage;
    }
    cfg.loop.duration_s = duration;
    if (duration > 0) cfg.sim.duration_s = duration;
  }
  if (pacing >= 0) cfg.sim.pacing = pacing;
  if (!check_path.empty())
    return check_checkpoint(check_path, config_path.empty() ? nullptr : &cfg, cfg.paths.checkpoint_max_age_s);

  // Least privilege, before any device or file is opened.
  const bool linux_backend = cfg.backend == config::Backend::Linux;
  const std::string state_dir = cfg.paths.state_dir.empty() ? first_entry(env("STATE_DIRECTORY")) : cfg.paths.state_dir;
  std::string note, err;
  if (!check_write_paths(cfg, state_dir, stats_path, note, err)) {
    std::fprintf(stderr, "qfusiond: refused: %s\n", err.c_str());
    return kExitUsage;
  }
  const bool root = ::geteuid() == 0;
  if (root && user.empty() && linux_backend && !allow_root) {
    std::fprintf(stderr,
                 "qfusiond: refusing to run the linux backend as root: use --user NAME (or systemd's User=), "
                 "or --allow-root for a development run\n");
    return kExitUsage;
  }
  // mlockall without CAP_IPC_LOCK needs RLIMIT_MEMLOCK: raised here while
  // CAP_SYS_RESOURCE may still be held (systemd: LimitMEMLOCK=infinity).
  if (linux_backend && cfg.realtime.mlockall) {
    const rlimit unlimited{RLIM_INFINITY, RLIM_INFINITY};
    ::setrlimit(RLIMIT_MEMLOCK, &unlimited);  // fails harmlessly when unprivileged
  }
  lb::PrivilegeRequest preq;
  preq.keep = lb::required_capabilities(linux_backend, cfg.realtime.sched_fifo_priority);
  preq.user = user;
  lb::PrivilegeReport prep;
  if (!lb::drop_privileges(preq, prep, err)) {
    std::fprintf(stderr, "qfusiond: cannot drop privileges: %s\n", err.c_str());
    return kExitRuntime;
  }
  std::fprintf(stderr, "qfusiond: %s\n", prep.summary().c_str());
  if (prep.uid == 0)
    std::fprintf(stderr, "qfusiond: note: running as uid 0 (without capabilities); use --user NAME in production\n");
  std::fprintf(stderr, "qfusiond: %s\n", note.c_str());
  // Output paths are checked here, with the run's own permissions: --stats
  // now; --record and the checkpoint directory when the backend opens them,
  // still before the first event.
  StatsFile stats_file;
  if (!stats_file.open(stats_path, err)) {
    std::fprintf(stderr, "qfusiond: %s\n", err.c_str());
    return kExitUsage;
  }

  // SIGINT / SIGTERM go to a signalfd (blocked before any thread starts:
  // the checkpoint writer is one).
  lb::block_shutdown_signals();
  std::unique_ptr<lb::Checkpointer> ckpt;
  if (!state_dir.empty()) {
    ckpt = std::make_unique<lb::Checkpointer>();
    lb::CheckpointerConfig cc;
    cc.dir = state_dir;
    cc.period_s = cfg.paths.checkpoint_period_s;
    cc.max_age_s = cfg.paths.checkpoint_max_age_s;
    if (!ckpt->start(cc, err)) {
      std::fprintf(stderr, "qfusiond: %s\n", err.c_str());
      return kExitRuntime;
    }
  }

  if (cfg.backend == config::Backend::Linux) return run_linux(cfg, stats_file, ckpt.get());

  const simulated::Print p = print == "all" ? simulated::Print::All
                            : print == "none" ? simulated::Print::None
                                              : simulated::Print::Shots;
  return run_sim(cfg, p, stats_file, ckpt.get());
}
