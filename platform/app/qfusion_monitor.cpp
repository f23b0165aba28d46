// qfusion-monitor: a terminal view of what qfusiond sends -- health and
// flags, bias and sigma, fringe decisions with counts, the last shots and a
// trace of the fused acceleration -- from the fused and status frames alone
// (docs/monitor.md).
//
//   qfusion-monitor --interface vcan0 [--config qfusiond.toml]
//   qfusion-monitor --candump out.log [--speed 4]      (a recording, at its own pace)
//
// Keys: q quits, space pauses / resumes a recording. The screen is redrawn
// --refresh-hz times a second and the process sleeps in poll() in between:
// a recording is read only at redraws; live frames wake it at most
// kMaxWakeHz times a second (the socket queues the rest).
// --no-ui runs the same loop without a terminal, for scripts: --dump FILE
// writes the key = value snapshot at exit, --duration S stops after S
// seconds, --exit-at-end stops when a recording ends.
//
// Exit status: 0 ok, 2 bad arguments, configuration, unreadable log or
// interface, no terminal for the view.
#include <CLI/CLI.hpp>

#include <poll.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <optional>
#include <string>

#include "load_config.hpp"
#include "qfusion/config/daemon_config.hpp"
#include "qfusion/monitor/candump_source.hpp"
#include "qfusion/monitor/curses_view.hpp"
#include "qfusion/monitor/monitor_state.hpp"
#include "qfusion/monitor/playback_clock.hpp"
#include "qfusion/monitor/screen_layout.hpp"
#include "qfusion/monitor/socketcan_source.hpp"

namespace {

using namespace qfusion;

constexpr int kMaxWakeHz = 50;        // live: socket wake-ups per second at most
constexpr int kMaxReadsPerWake = 100000;  // live: bound one drain (a flood cannot starve the keys)

volatile sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

std::int64_t now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void install_signals() {
  struct sigaction sa{};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: poll returns EINTR and the loop sees g_stop
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGHUP, &sa, nullptr);  // the terminal closed: exit the same way (--dump still written)
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"qfusion-monitor: live view of qfusiond's fused and status frames"};
  std::string config_path, interface, candump_path, dump_path;
  double speed = 1.0, refresh_hz = 4.0, stale_s = 1.0, duration_s = 0.0;
  bool no_ui = false, exit_at_end = false;
  app.add_option("--config", config_path, "qfusiond configuration (TOML): the fused and status frame ids")
      ->check(CLI::ExistingFile);
  auto* o_if = app.add_option("--interface", interface, "SocketCAN interface to read (e.g. vcan0)");
  app.add_option("--candump", candump_path, "A candump log of qfusiond's output, played at its own pace")
      ->check(CLI::ExistingFile)
      ->excludes(o_if);
  app.add_option("--speed", speed, "Recording playback speed (log seconds per second)")->check(CLI::Range(1e-3, 1e6));
  app.add_option("--refresh-hz", refresh_hz, "Screen redraws per second")->check(CLI::Range(0.1, 50.0));
  app.add_option("--stale-s", stale_s, "No fused or status frame for this long: shown STALE")
      ->check(CLI::Range(0.01, 3600.0));
  app.add_option("--dump", dump_path, "Write a key = value snapshot of the state here at exit");
  app.add_option("--duration", duration_s, "Stop after this many seconds (0: until q or a signal)")
      ->check(CLI::Range(0.0, 1e9));
  app.add_flag("--no-ui", no_ui, "No terminal view (scripts: with --dump)");
  app.add_flag("--exit-at-end", exit_at_end, "Stop when the recording has played to its end");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (interface.empty() == candump_path.empty()) {
    std::fprintf(stderr, "qfusion-monitor: give one of --interface IF or --candump FILE\n");
    return 2;
  }
  config::DaemonConfig cfg;
  if (!app::load_config_or_report("qfusion-monitor", config_path, cfg)) return 2;

  monitor::MonitorModel model(cfg.can.ids, static_cast<std::int64_t>(stale_s * 1e9));
  monitor::ScreenInfo info;
  info.recording = !candump_path.empty();
  info.speed = speed;
  info.source = info.recording ? "candump " + candump_path : interface;

  monitor::CandumpSource log;
  monitor::SocketCanSource bus;
  std::string err;
  if (info.recording ? !log.open(candump_path, err) : !bus.open(interface, cfg.can.ids, err)) {
    std::fprintf(stderr, "qfusion-monitor: %s\n", err.c_str());
    return 2;
  }
  monitor::CursesView view;
  if (!no_ui && !view.open(err)) {
    std::fprintf(stderr, "qfusion-monitor: %s\n", err.c_str());
    return 2;
  }
  install_signals();

  const std::int64_t period = static_cast<std::int64_t>(1e9 / refresh_hz);
  const std::int64_t wake_gap = 1'000'000'000 / kMaxWakeHz;
  const std::int64_t start = now_ns();
  std::int64_t next_redraw = start;
  std::int64_t last_drain = start - wake_gap;
  std::optional<monitor::PlaybackClock> clock;
  protocol::CandumpRecord pending{};
  bool have_pending = false;
  bool quit = false;
  std::int64_t source_now = start;

  while (!quit && g_stop == 0) {
    const std::int64_t now = now_ns();
    if (info.recording) {
      if (!have_pending && !info.ended) {
        have_pending = log.next(pending);
        if (!have_pending) info.ended = true;
        if (have_pending && !clock) clock.emplace(pending.t, now, speed);
      }
      const std::int64_t due = clock ? clock->log_now(now) : 0;
      while (have_pending && pending.t <= due) {
        model.on_frame(pending.frame, pending.t);
        have_pending = log.next(pending);
        if (!have_pending) info.ended = true;
      }
      source_now = due;
      info.source_errors = log.bad_lines();
      info.paused = clock && clock->paused();
    } else {
      if (now - last_drain >= wake_gap) {
        protocol::CanFrame f{};
        for (int i = 0; i < kMaxReadsPerWake && bus.read(f); ++i) model.on_frame(f, now);
        last_drain = now;
      }
      source_now = now;
      info.source_errors = bus.read_errors();
    }
    if (duration_s > 0 && static_cast<double>(now - start) >= duration_s * 1e9) break;
    if (exit_at_end && info.ended) break;
    if (now >= next_redraw) {
      if (!no_ui) {
        info.age_ns = model.age_ns(source_now);
        info.stale = model.stale(source_now);
        view.paint(monitor::screen_lines(model.state(), info, view.columns(), view.rows()));
      }
      next_redraw += period;
      if (next_redraw <= now) next_redraw = now + period;  // fell behind: no catch-up burst
    }
    // Sleep to the next redraw; live, also until a frame (not sooner than wake_gap after a drain).
    std::int64_t wake = next_redraw;
    pollfd fds[2];
    nfds_t n = 0;
    if (!no_ui) fds[n++] = pollfd{STDIN_FILENO, POLLIN, 0};
    if (!info.recording) {
      if (now - last_drain >= wake_gap)
        fds[n++] = pollfd{bus.fd(), POLLIN, 0};
      else if (last_drain + wake_gap < wake)
        wake = last_drain + wake_gap;
    }
    if (duration_s > 0) wake = std::min(wake, start + static_cast<std::int64_t>(duration_s * 1e9));
    const std::int64_t ms = std::max<std::int64_t>(0, (wake - now + 999'999) / 1'000'000);
    if (::poll(fds, n, static_cast<int>(ms)) < 0 && errno != EINTR) break;
    // The terminal went away: stop rather than spin on a hung-up stdin.
    if (!no_ui && (fds[0].revents & (POLLHUP | POLLERR | POLLNVAL)) != 0) break;
    if (!no_ui) {
      for (int k = view.key(); k != -1; k = view.key()) {
        if (k == 'q' || k == 'Q') quit = true;
        if (k == ' ' && clock) clock->toggle_pause(now_ns());
        if (monitor::CursesView::is_resize(k)) next_redraw = now_ns();  // repaint at the new size now
      }
    }
  }
  view.close();
  info.age_ns = model.age_ns(source_now);
  info.stale = model.stale(source_now);
  if (!dump_path.empty()) {
    std::ofstream out(dump_path);
    out << monitor::snapshot_text(model.state(), info);
    if (!out) {
      std::fprintf(stderr, "qfusion-monitor: cannot write %s\n", dump_path.c_str());
      return 2;
    }
  }
  const auto& c = model.state().counts;
  std::printf("qfusion-monitor: %llu frames (%llu fused, %llu status sets), %llu bad\n",
              static_cast<unsigned long long>(c.frames), static_cast<unsigned long long>(c.fused),
              static_cast<unsigned long long>(c.status_sets), static_cast<unsigned long long>(c.bad_total()));
  return 0;
}
