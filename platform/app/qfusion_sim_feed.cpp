// qfusion-sim-feed: plays a simulated scenario on the real kernel stacks, in
// real time, for the HIL tests (and for bench testing a board):
//   classical samples and atom readouts -> CAN frames (protocol::Encoder) on a
//                                          SocketCAN interface,
//   shot triggers                        -> rising edges on a gpio-sim line
//                                          (writes pull-up / pull-down to the
//                                          line's sysfs "pull" attribute),
// and writes the scenario's truth to a file for the assertions. The scenario
// and the frame ids come from the same TOML file qfusiond reads ([sim],
// [engine], [can.ids]), so `qfusiond --backend sim` with that file runs the
// very same scenario.
//
// Faults (--fault KIND@INDEX[:VALUE], repeatable): sim_feed_faults.hpp.
//
// CAN FD (can.fd, set or derived from engine.classical.rate_hz > 1 kHz):
// the classical samples go out as batch frames on can.ids.classical_batch,
// --batch samples each (default 8: 48-byte frames, 500 frames/s at 4 kHz),
// each sent at its last sample's time (absolute deadlines from one start:
// no drift), its LastSampleAge the measured delay from that instant to the
// write. The sample faults (bad-crc, wrong-dlc, unknown-id, counter-gap, burst)
// are classic-frame faults and refused in this mode; the truth file is the
// same (one "c" line per sample).
#include <sched.h>
#include <time.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "qfusion/linux/can_socket.hpp"
#include "qfusion/linux/clock_map.hpp"
#include "qfusion/protocol/can_codec.hpp"
#include "load_config.hpp"
#include "qfusion/config/daemon_config.hpp"
#include "qfusion/config/sim_scenario.hpp"
#include "qfusion/sim/scenario.hpp"
#include "sim_feed_clock.hpp"
#include "sim_feed_faults.hpp"
#include "sim_feed_pull.hpp"

namespace lb = qfusion::linux_backend;
namespace proto = qfusion::protocol;
namespace hal = qfusion::hal;
namespace sim = qfusion::sim;
using qfusion::sim_feed::Faults;
using qfusion::sim_feed::parse_fault;
using qfusion::sim_feed::Pull;
using qfusion::sim_feed::sleep_until;

int main(int argc, char** argv) {
  CLI::App app{"qfusion-sim-feed: play a simulated scenario as CAN frames and gpio-sim edges, in real time"};
  std::string config_path, iface, pull_path, truth_path;
  double duration = -1.0, lead_s = 0.3, speed = 1.0;
  std::int64_t seed = -1;
  std::vector<std::string> fault_specs;
  bool fifo = false;
  int batch = 8;
  app.add_option("--config", config_path, "qfusiond TOML: [sim] scenario, [engine] sensors, [can] interface and ids");
  app.add_option("--interface", iface, "SocketCAN interface (default: the config's can.interface)");
  app.add_option("--gpio-pull", pull_path, "gpio-sim line's sysfs 'pull' file (e.g. .../sim_gpio3/pull); none: no edges");
  app.add_option("--truth", truth_path, "Write the scenario's truth to FILE");
  CLI::Option* duration_opt = app.add_option("--duration", duration, "Scenario duration [s] (default: sim.duration_s)");
  app.add_option("--seed", seed, "Scenario seed (default: sim.seed)");
  app.add_option("--lead", lead_s, "Delay before the first event [s]")->capture_default_str();
  app.add_option("--speed", speed, "Playback speed (1 = real time)")->capture_default_str();
  app.add_option("--fault", fault_specs, "Fault to inject (repeatable), see the source header");
  app.add_flag("--fifo", fifo, "Run at SCHED_FIFO 50 (if permitted)");
  app.add_option("--batch", batch, "CAN FD: samples per batch frame")
      ->check(CLI::Range(1, proto::kMaxBatchSamples))
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  Faults faults;
  std::string err;
  for (const auto& s : fault_specs) {
    if (!parse_fault(s, faults, err)) {
      std::cerr << "qfusion-sim-feed: " << err << "\n";
      return 2;
    }
  }

  qfusion::config::DaemonConfig cfg;
  if (!qfusion::app::load_config_or_report("qfusion-sim-feed", config_path, cfg)) return 2;
  if (duration_opt->count() > 0) {
    if (!(std::isfinite(duration) && duration > 0.0)) {
      std::cerr << "qfusion-sim-feed: --duration " << duration << ": must be a duration > 0 s\n";
      return 2;
    }
    cfg.sim.duration_s = duration;
  }
  if (seed >= 0) cfg.sim.seed = static_cast<std::uint64_t>(seed);
  if (iface.empty()) iface = cfg.can.interface;
  if (!(std::isfinite(speed) && speed > 0)) {
    std::cerr << "qfusion-sim-feed: --speed must be > 0\n";
    return 2;
  }
  const double duration_s = cfg.sim.duration_s;
  const double const_bias = cfg.sim.const_bias;
  const std::uint64_t scenario_seed = cfg.sim.seed;
  sim::ScenarioConfig sc;
  if (!qfusion::config::scenario_config(cfg, sc, err)) {
    std::cerr << "qfusion-sim-feed: " << err << "\n";
    return 2;
  }
  sim::Scenario scenario(sc);
  const proto::FrameIds ids = cfg.can.ids;
  proto::Encoder enc(ids);
  const bool fd = cfg.can.fd;
  if (fd && (!faults.bad_crc.empty() || !faults.wrong_dlc.empty() || !faults.unknown_id.empty() ||
             !faults.counter_gap.empty() || !faults.burst.empty())) {
    std::cerr << "qfusion-sim-feed: the sample faults (bad-crc, wrong-dlc, unknown-id, counter-gap, burst) are "
                 "classic-frame faults; this configuration sends CAN FD batch frames (can.fd)\n";
    return 2;
  }

  lb::CanSocket can;
  lb::CanSocketConfig cc;
  cc.interface = iface;
  cc.error_frames = false;
  cc.timestamping = false;
  cc.fd = fd;
  if (!can.open(cc, err)) {
    std::cerr << "qfusion-sim-feed: " << err << "\n";
    return 1;
  }
  Pull pull;
  if (!pull.open(pull_path, err)) {
    std::cerr << "qfusion-sim-feed: " << err << "\n";
    return 1;
  }
  std::ofstream truth;
  if (!truth_path.empty()) {
    truth.open(truth_path);
    if (!truth) {
      std::cerr << "qfusion-sim-feed: cannot write " << truth_path << "\n";
      return 1;
    }
    truth.precision(17);
  }
  if (fifo) {
    sched_param sp{};
    sp.sched_priority = 50;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) std::cerr << "qfusion-sim-feed: SCHED_FIFO not permitted\n";
  }

  // CAN FD (fast input): the whole scenario is simulated before the start,
  // its classical truth lines formatted then, so the real-time loop only
  // encodes and sends (at 4 kHz, simulating and printing 17-digit truth
  // in the loop made the feeder fall seconds behind under emulation).
  struct PreEvent {
    hal::InputEvent ev;
    bool has_shot = false;
    sim::ShotTruth shot{};
  };
  std::vector<PreEvent> pre;
  std::ostringstream c_lines;
  c_lines.precision(17);
  if (fd) {
    hal::InputEvent e;
    while (scenario.next(e)) {
      PreEvent p{e};
      if (e.kind == hal::InputEvent::Kind::Classical) {
        const sim::ClassicalTruth& tr = scenario.last_classical();
        c_lines << "c " << e.classical.seq << " " << (e.classical.t - scenario.t_start()) << " " << tr.a << " "
                << tr.bias << " " << e.classical.accel << " 1\n";
      } else if (e.kind == hal::InputEvent::Kind::Readout) {
        if (const sim::ShotTruth* st = scenario.shot_truth(e.readout.seq)) {
          p.has_shot = true;
          p.shot = *st;
        }
      }
      pre.push_back(p);
    }
  }
  std::size_t pre_next = 0;
  const PreEvent* cur = nullptr;
  auto next_event = [&](hal::InputEvent& out) {
    if (!fd) return scenario.next(out);
    if (pre_next >= pre.size()) return false;
    cur = &pre[pre_next++];
    out = cur->ev;
    return true;
  };

  const lb::Ns t0 = lb::mono_now() + static_cast<lb::Ns>(lead_s * 1e9);
  auto wall = [&](hal::TimeNs t) {
    return t0 + static_cast<lb::Ns>(static_cast<double>(t - scenario.t_start()) / speed);
  };
  if (truth) {
    truth << "# qfusion-sim-feed truth v1\n";
    truth << "meta t0_mono_ns " << t0 << " duration_s " << duration_s << " seed " << scenario_seed << " const_bias "
          << const_bias << "\n";
    truth << "# c seq t_rel_ns a_true bias accel sent\n# s seq t_trigger_rel_ns a_eff branch n edge readout\n";
    if (fd) truth << "# classical input: CAN FD batch frames of " << batch << " samples\n" << c_lines.str();
  }

  std::uint64_t sent = 0, skipped = 0, burst_sent = 0, burst_dropped = 0;
  lb::Ns pulldown_at = -1;
  auto service_pulldown = [&](lb::Ns before) {
    if (pulldown_at >= 0 && pulldown_at <= before) {
      sleep_until(pulldown_at);
      pull.set(false);
      pulldown_at = -1;
    }
  };
  // Edges written late (the host stalled the feeder): the trigger rules see
  // a longer gap than the scenario has, so the test can name the cause.
  std::uint64_t late_edges = 0;
  lb::Ns max_edge_late = 0;
  auto edge = [&](lb::Ns at) {
    sleep_until(at);
    pull.set(true);
    const lb::Ns late = lb::mono_now() - at;
    max_edge_late = std::max(max_edge_late, late);
    if (late > 100'000'000) late_edges++;
    pulldown_at = at + 1'000'000;
  };
  std::map<std::uint32_t, bool> shot_edge, shot_readout;
  // Edges and frames sent later than their event (late / extra edges), in
  // time order, and early edges, sent when the scenario reaches their time.
  std::multimap<lb::Ns, proto::CanFrame> later_frames;
  std::multimap<lb::Ns, int> later_edges;
  auto service_later = [&](lb::Ns before) {
    for (;;) {
      const bool e = !later_edges.empty() && later_edges.begin()->first <= before;
      const bool f = !later_frames.empty() && later_frames.begin()->first <= before;
      if (!e && !f) return;
      if (e && (!f || later_edges.begin()->first <= later_frames.begin()->first)) {
        const lb::Ns at = later_edges.begin()->first;
        later_edges.erase(later_edges.begin());
        service_pulldown(at);
        edge(at);
      } else {
        const lb::Ns at = later_frames.begin()->first;
        const proto::CanFrame fr = later_frames.begin()->second;
        later_frames.erase(later_frames.begin());
        sleep_until(at);
        if (can.send(fr.id, fr.dlc, fr.data)) sent++;
      }
    }
  };
  for (const auto& [n, ms] : faults.early_edge) later_edges.emplace(wall(scenario.trigger_time(n)) - ms * 1'000'000LL, 0);
  auto send = [&](const proto::CanFrame& f) {
    if (can.send(f.id, f.dlc, f.data)) sent++;
  };
  // CAN FD: the samples of the batch being filled, sent at the last one's time.
  hal::ClassicalSample pending[proto::kMaxBatchSamples];
  int n_pending = 0;
  lb::Ns pending_at = 0;
  std::uint64_t batch_frames = 0, batch_dropped = 0;
  double max_age_us = 0.0, sum_age_us = 0.0;
  auto send_batch = [&]() {
    if (n_pending == 0) return;
    sleep_until(pending_at);
    const lb::Ns now = lb::mono_now();
    const double age_us = static_cast<double>(std::max<lb::Ns>(0, now - pending_at)) * 1e-3;
    proto::CanFrame f{};
    if (enc.classical_batch(pending, n_pending, static_cast<std::uint32_t>(std::llround(age_us)), f)) {
      if (can.send_fd(f.id, f.dlc, f.data, (f.flags & proto::kCanFdBrs) != 0)) {
        sent++;
        batch_frames++;
      } else {
        batch_dropped++;
      }
    }
    max_age_us = std::max(max_age_us, age_us);
    sum_age_us += age_us;
    n_pending = 0;
  };

  hal::InputEvent ev;
  while (next_event(ev)) {
    const hal::TimeNs t = hal::event_time(ev);
    const lb::Ns at = wall(t);
    service_later(at);
    service_pulldown(at);
    if (ev.kind == hal::InputEvent::Kind::Classical && fd) {
      const auto& s = ev.classical;
      // A batch holds consecutive counters only (a scenario has no gaps).
      if (n_pending > 0 && s.seq != pending[0].seq + static_cast<std::uint32_t>(n_pending)) send_batch();
      pending[n_pending++] = s;
      pending_at = at;
      if (n_pending == batch) send_batch();
    } else if (ev.kind == hal::InputEvent::Kind::Classical) {
      const auto& s = ev.classical;
      const sim::ClassicalTruth& tr = scenario.last_classical();
      const bool gap = faults.counter_gap.count(s.seq) != 0;
      proto::CanFrame f = enc.classical(s);
      if (faults.bad_crc.count(s.seq)) f.data[7] = static_cast<std::uint8_t>(f.data[7] ^ 0xFF);
      if (faults.wrong_dlc.count(s.seq)) f.dlc = 6;
      sleep_until(at);
      if (!gap) {
        send(f);
      } else {
        skipped++;
      }
      if (truth)
        truth << "c " << s.seq << " " << (s.t - scenario.t_start()) << " " << tr.a << " " << tr.bias << " "
              << s.accel << " " << (gap ? 0 : 1) << (faults.bad_crc.count(s.seq) || faults.wrong_dlc.count(s.seq) ? " bad" : "")
              << "\n";
      if (faults.unknown_id.count(s.seq)) {
        proto::CanFrame u{};
        u.id = 0x555;
        u.dlc = 8;
        u.data[7] = proto::frame_crc(u.id, u.data);
        send(u);
      }
      if (auto b = faults.burst.find(s.seq); b != faults.burst.end()) {
        sched_param old{};
        const int old_policy = sched_getscheduler(0);
        sched_getparam(0, &old);
        sched_param sp{};
        sp.sched_priority = 80;
        const bool rt = sched_setscheduler(0, SCHED_FIFO, &sp) == 0;
        proto::CanFrame bf{};
        bf.id = ids.readout[0];
        bf.dlc = 8;
        bf.data[6] = 0xFC;  // channel 0 with every reserved bit set
        for (int i = 0; i < b->second; ++i) {
          bf.data[0] = static_cast<std::uint8_t>(i);
          bf.data[7] = proto::frame_crc(bf.id, bf.data);
          if (can.send(bf.id, bf.dlc, bf.data)) {
            burst_sent++;
          } else {
            burst_dropped++;
            usleep(50);
          }
        }
        sched_setscheduler(0, old_policy, &old);
        std::cerr << "qfusion-sim-feed: burst of " << b->second << " frames after sample " << s.seq
                  << (rt ? " (SCHED_FIFO 80)" : " (no SCHED_FIFO)") << ", " << burst_dropped << " not queued\n";
      }
    } else if (ev.kind == hal::InputEvent::Kind::Trigger) {
      const std::uint32_t n = ev.trigger.seq;
      const bool lost = faults.missing_trigger.count(n) || faults.orphan_readout.count(n);
      shot_edge[n] = !lost;
      const auto late = faults.late_edge.find(n);
      if (late != faults.late_edge.end()) {
        later_edges.emplace(at + late->second * 1'000'000LL, 0);
      } else if (!lost && faults.early_edge.count(n) == 0) {
        edge(at);
      }
      if (auto x = faults.extra_edge.find(n); x != faults.extra_edge.end()) {
        later_edges.emplace(at + x->second * 1'000'000LL, 0);
      }
      if (faults.double_trigger.count(n)) {
        service_pulldown(at + 2'000'000);
        edge(at + 3'000'000);
      }
    } else {
      const auto& r = ev.readout;
      const bool drop = faults.missing_trigger.count(r.seq) != 0;
      shot_readout[r.seq] = !drop;
      const auto late = faults.late_edge.find(r.seq);
      if (!drop && late != faults.late_edge.end()) {
        later_frames.emplace(at + late->second * 1'000'000LL, enc.readout(r));
      } else if (!drop) {
        proto::CanFrame f = enc.readout(r);
        sleep_until(at);
        send(f);
      }
      if (truth && r.channel == 0) {
        const sim::ShotTruth* st = !fd ? scenario.shot_truth(r.seq) : (cur->has_shot ? &cur->shot : nullptr);
        if (st)
          truth << "s " << r.seq << " " << (st->t_trigger - scenario.t_start()) << " " << st->a_eff << " "
                << static_cast<int>(st->ch[0].branch) << " " << st->ch[0].n << " " << (shot_edge[r.seq] ? 1 : 0) << " "
                << (drop ? 0 : 1) << "\n";
      }
    }
  }
  send_batch();
  service_later(INT64_MAX);
  service_pulldown(INT64_MAX);
  if (truth) truth << "end sent " << sent << " skipped " << skipped << " edges " << pull.edges() << " burst "
                   << burst_sent << " late_edges " << late_edges << " max_edge_late_ms "
                   << static_cast<double>(max_edge_late) * 1e-6 << "\n";
  if (fd)
    std::cerr << "qfusion-sim-feed: CAN FD: " << batch_frames << " batch frames of up to " << batch << " samples, "
              << batch_dropped << " not queued, LastSampleAge mean "
              << (batch_frames + batch_dropped > 0 ? sum_age_us / static_cast<double>(batch_frames + batch_dropped) : 0.0)
              << " us, max " << max_age_us << " us\n";
  std::cerr << "qfusion-sim-feed: " << sent << " frames, " << pull.edges() << " edges, " << burst_sent
            << " burst frames in " << static_cast<double>(lb::mono_now() - t0) * 1e-9 << " s\n";
  return 0;
}
