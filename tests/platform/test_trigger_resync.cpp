// Trigger-line faults at replay level: a simulated session with one edge
// moved, removed or doubled goes through the daemon's path (wire frames and
// edges, EventAssembler, engine) with the example configuration's trigger
// rule, is recorded, and is replayed from the files. Quantum aiding must
// come back within a few shots (the readout resync of event_assembler.hpp),
// and the replay must stay bit-identical to the live run. Also the keys that
// feed the rule (gpio.resync_after, the engine's pairing window).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <string>
#include <unistd.h>
#include <utility>
#include <vector>

#include "qfusion/config/daemon_config.hpp"
#include "qfusion/config/sim_scenario.hpp"
#include "qfusion/protocol/recording.hpp"
#include "qfusion/protocol/replay.hpp"
#include "qfusion/protocol/wire_feed.hpp"
#include "qfusion/sim/scenario.hpp"
#include "bit_equal.hpp"
#include "live_run.hpp"
#include "recording_sink.hpp"

using namespace qfusion::protocol;
namespace hal = qfusion::hal;
namespace config = qfusion::config;
namespace sim = qfusion::sim;
namespace fs = std::filesystem;
using qfusion::testsupport::LiveRun;
using qfusion::testsupport::RecordingSink;
using qfusion::testsupport::same_bits;

namespace {

constexpr std::uint32_t kFaultShot = 10;     // the cycle whose edge is disturbed
constexpr double kDuration = 60.0;           // s; aiding_timeout_s is 10 s
constexpr hal::TimeNs kShift = 577'000'000;  // the 0.577 s: gap 1.577 cycles > missing_factor 1.5
constexpr hal::TimeNs kDoubleAfter = 300'000'000;  // beyond min_cycle_s 0.2: not a glitch

enum class EdgeFault { None, Late, Early, Missing, Double, Restart };

const char* name(EdgeFault f) {
  switch (f) {
    case EdgeFault::None: return "none";
    case EdgeFault::Late: return "late";
    case EdgeFault::Early: return "early";
    case EdgeFault::Missing: return "missing";
    case EdgeFault::Double: return "double";
    case EdgeFault::Restart: return "restart";
  }
  return "?";
}

config::DaemonConfig example_config(int resync_after) {
  config::DaemonConfig cfg;
  const config::ConfigResult r = config::load_config_file(QFUSION_EXAMPLE_CONFIG, cfg);
  REQUIRE(r.ok);
  cfg.sim.duration_s = kDuration;
  cfg.sim.seed = 3;
  cfg.gpio.resync_after = resync_after;
  return cfg;
}

// The scenario as it appears on the wire, with the fault applied, in time order.
std::vector<WireItem> faulted_wire(const config::DaemonConfig& cfg, EdgeFault fault, hal::TimeNs& t_start) {
  sim::ScenarioConfig sc;
  std::string err;
  REQUIRE(config::scenario_config(cfg, sc, err));
  sim::Scenario scen(sc);
  t_start = scen.t_start();
  WireFeed feed(scen, cfg.can.ids, "gpiochip0", 0);
  std::vector<WireItem> items;
  WireItem w;
  while (feed.next(w)) {
    const bool edge = w.is_edge;
    const bool readout = !edge && w.source.kind == hal::InputEvent::Kind::Readout;
    const std::uint32_t shot = edge ? w.source.trigger.seq : (readout ? w.source.readout.seq : 0);
    const bool hit = (edge || readout) && shot == kFaultShot;
    // Restart: the daemon comes up at cycle 10, the sensor has been running.
    if (fault == EdgeFault::Restart && (edge || readout ? shot < kFaultShot : w.t < t_start + 10'000'000'000)) continue;
    if (hit && (fault == EdgeFault::Late || fault == EdgeFault::Early)) {
      // The cycle ran late (early): its edge and its readout move together.
      const hal::TimeNs d = fault == EdgeFault::Late ? kShift : -kShift;
      w.t += d;
      if (edge) w.edge.t += d;
    }
    if (hit && edge && fault == EdgeFault::Missing) continue;
    items.push_back(w);
    if (hit && edge && fault == EdgeFault::Double) {
      WireItem extra = w;
      extra.t += kDoubleAfter;
      extra.edge.t += kDoubleAfter;
      items.push_back(extra);
    }
  }
  std::stable_sort(items.begin(), items.end(), [](const WireItem& a, const WireItem& b) { return a.t < b.t; });
  return items;
}

struct Run {
  RecordingSink sink;
  TriggerCounters tc;
  std::int32_t offset = 0;
  std::uint64_t accepted = 0;
};

// The cycles (by trigger time: the numbering is what is under test) that
// ended in an accepted shot.
std::vector<bool> accepted_cycles(const Run& r, hal::TimeNs t_start) {
  std::vector<bool> ok(static_cast<std::size_t>(kDuration), false);  // one cycle per second (sim.shot_period_s)
  for (const hal::ShotStatus& st : r.sink.shots) {
    if (st.decision != hal::ShotDecision::Accepted) continue;
    const auto c = static_cast<std::size_t>((st.t_trigger - t_start) / 1'000'000'000);
    if (c < ok.size()) ok[c] = true;
  }
  return ok;
}

// A faulted run against the undisturbed one.
struct Score {
  std::uint64_t cycles = 0;      // cycles the daemon was up for that the clean run accepted
  std::uint64_t lost = 0;        // of those, without an accepted shot here
  std::uint64_t lost_late = 0;   // lost more than 3 cycles after the fault, not by the resolver's own rules
  std::uint64_t no_aiding = 0;   // fused outputs flagged NoQuantumAiding after the first aided one
  bool last_aided = false;       // the last fused output is aided
};

// A late cycle refused by the resolver's own rules (ambiguous, near a
// fringe peak, too wide a prior) is the shot's, not the resync's: a
// restarted engine's prior differs from the clean run's (a fresh filter,
// and the window smoother still learning the dynamics), so the same shot
// can fall either side of the ambiguity bound.
bool resolver_refusal(const Run& r, std::size_t cycle, hal::TimeNs t_start) {
  for (const hal::ShotStatus& st : r.sink.shots) {
    if (static_cast<std::size_t>((st.t_trigger - t_start) / 1'000'000'000) != cycle) continue;
    return st.decision == hal::ShotDecision::RejectedAmbiguous || st.decision == hal::ShotDecision::RejectedLowSlope ||
           st.decision == hal::ShotDecision::RejectedPriorTooWide;
  }
  return false;
}

Score score(const Run& r, const std::vector<bool>& clean, hal::TimeNs t_start, EdgeFault fault) {
  Score s;
  const std::vector<bool> ok = accepted_cycles(r, t_start);
  const std::size_t first = fault == EdgeFault::Restart ? kFaultShot : 0;
  for (std::size_t c = first; c < ok.size(); ++c) {
    if (!clean[c]) continue;  // refused anyway (the resolver's own refusals)
    ++s.cycles;
    if (ok[c]) continue;
    ++s.lost;
    if (c > kFaultShot + 3 && !resolver_refusal(r, c, t_start)) ++s.lost_late;
  }
  bool aided_once = false;
  for (const hal::FusedOutput& o : r.sink.fused) {
    const bool no = (o.flags & hal::fused_flags::kNoQuantumAiding) != 0;
    if (!no) aided_once = true;
    if (aided_once && no) ++s.no_aiding;
  }
  s.last_aided = !r.sink.fused.empty() && !(r.sink.fused.back().flags & hal::fused_flags::kNoQuantumAiding);
  return s;
}

struct TempDir {
  fs::path path;
  TempDir() {
    static int n = 0;
    path = fs::temp_directory_path() / ("qfusion-resync-test-" + std::to_string(::getpid()) + "-" + std::to_string(n++));
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string file(const char* f) const { return (path / f).string(); }
};

// Live: qfusiond's pipeline (push each wire item, release all: hold 0),
// recorded. Then the replay of the recorded files must give the same outputs
// bit for bit.
Run run_live_and_replay(const config::DaemonConfig& cfg, EdgeFault fault, hal::TimeNs& t_start) {
  const std::vector<WireItem> items = faulted_wire(cfg, fault, t_start);
  TempDir dir;
  RecordingWriter w;
  std::string err;
  REQUIRE(w.open(dir.file("can.log"), dir.file("gpio.log"), "", "vcan0", err));
  Run live;
  LiveRun lp(qfusion::pipeline::PipelineConfig{cfg.can.ids, cfg.trigger(), cfg.engine}, &w);
  for (const WireItem& wi : items) lp.receive_item(wi);
  lp.finish();
  REQUIRE(w.close(err));
  REQUIRE(lp.refused == 0);
  live.sink = std::move(lp.sink);
  live.tc = lp.pipe().assembler().trigger_counters();
  live.offset = lp.pipe().assembler().readout_offset();

  Recording rec;
  std::vector<std::string> errors;
  REQUIRE(load_recording(dir.file("can.log"), dir.file("gpio.log"), rec, errors));
  REQUIRE(errors.empty());
  RecordingSink replayed;
  Replayer rp(cfg.engine, cfg.can.ids, cfg.trigger());
  rp.set_output_sink(&replayed);
  rp.run(rec);
  REQUIRE(replayed.fused.size() == live.sink.fused.size());
  REQUIRE(replayed.shots.size() == live.sink.shots.size());
  std::size_t bad = 0;
  for (std::size_t i = 0; i < replayed.fused.size(); ++i) bad += same_bits(replayed.fused[i], live.sink.fused[i]) ? 0 : 1;
  for (std::size_t i = 0; i < replayed.shots.size(); ++i) bad += same_bits(replayed.shots[i], live.sink.shots[i]) ? 0 : 1;
  CHECK(bad == 0);
  CHECK(rp.assembler().trigger_counters().resyncs == live.tc.resyncs);
  return live;
}

}  // namespace

TEST_CASE("quantum aiding recovers within a few shots after a late, early, missing or doubled trigger edge") {
  // Bound, per fault: the readouts withheld before the resync (resync_after
  // - 1 = 1), the disturbed cycle's own shot (moved: its readout was
  // simulated for the undisturbed time and is refused; restart: the fresh
  // engine's first shot may be ambiguous), one more for the new prior: at
  // most resync_after + 1 = 3 cycles, none later than 3 cycles after it.
  struct Case {
    EdgeFault fault;
    std::uint64_t resyncs;
    std::int32_t offset;
  };
  const Case cases[] = {{EdgeFault::Late, 1, -1},   {EdgeFault::Early, 1, -1},   {EdgeFault::Missing, 0, 0},
                        {EdgeFault::Double, 1, -1}, {EdgeFault::Restart, 1, 10}};
  const config::DaemonConfig cfg = example_config(2);
  hal::TimeNs t0 = 0;
  const Run clean_run = run_live_and_replay(cfg, EdgeFault::None, t0);
  const std::vector<bool> clean = accepted_cycles(clean_run, t0);
  CHECK(clean_run.tc.resyncs == 0);
  CHECK(clean_run.tc.readout_mismatches == 0);
  for (const Case& c : cases) {
    const Run r = run_live_and_replay(cfg, c.fault, t0);
    const Score s = score(r, clean, t0, c.fault);
    INFO("edge fault " << name(c.fault) << ": " << s.lost << " of " << s.cycles << " cycles lost, "
                       << s.lost_late << " late, " << s.no_aiding << " outputs without aiding, resyncs "
                       << r.tc.resyncs << ", offset " << r.offset << ", withheld " << r.tc.readouts_withheld);
    CHECK(s.cycles >= 40);
    CHECK(s.lost <= static_cast<std::uint64_t>(cfg.gpio.resync_after) + 1u);
    CHECK(s.lost_late == 0);
    CHECK(s.no_aiding == 0);
    CHECK(s.last_aided);
    CHECK(r.tc.resyncs == c.resyncs);
    CHECK(r.offset == c.offset);
  }
}

TEST_CASE("without the readout resync the same edge faults lose every later shot") {
  // The control: the faults above do misnumber the triggers (so the test
  // above is not passing on a harmless disturbance). resync_after = 0.
  const config::DaemonConfig cfg = example_config(0);
  hal::TimeNs t0 = 0;
  const std::vector<bool> clean = accepted_cycles(run_live_and_replay(cfg, EdgeFault::None, t0), t0);
  for (EdgeFault f : {EdgeFault::Late, EdgeFault::Early, EdgeFault::Double, EdgeFault::Restart}) {
    const Run r = run_live_and_replay(cfg, f, t0);
    const Score s = score(r, clean, t0, f);
    INFO("edge fault " << name(f) << ": " << s.lost << " of " << s.cycles << " cycles lost");
    CHECK(s.lost + kFaultShot + 3 >= s.cycles);  // every cycle from shortly after the fault on
    CHECK_FALSE(s.last_aided);
    CHECK(r.tc.resyncs == 0);
  }
}

TEST_CASE("gpio.resync_after and the engine's pairing window reach the trigger rule") {
  config::DaemonConfig c;
  REQUIRE(config::parse_config("", c).ok);
  CHECK(c.trigger().resync_after == 2);
  CHECK(c.trigger().readout_min_ns == 2'000'000);    // 2T, T = 1 ms
  CHECK(c.trigger().readout_max_ns == 500'000'000);  // engine.timing.max_readout_latency_s
  config::DaemonConfig d;
  REQUIRE(config::parse_config("[gpio]\nresync_after = 0\n[engine.atom]\nhalf_interrogation_s = 2e-3\n"
                               "[engine.timing]\nmax_readout_latency_s = 0.3\n",
                               d)
              .ok);
  CHECK(d.trigger().resync_after == 0);
  CHECK(d.trigger().readout_min_ns == 4'000'000);
  CHECK(d.trigger().readout_max_ns == 300'000'000);
  for (const char* bad : {"[gpio]\nresync_after = 33\n", "[gpio]\nresync_after = -1\n", "[gpio]\nresync_after = 1.5\n"}) {
    config::DaemonConfig e;
    const config::ConfigResult r = config::parse_config(bad, e);
    INFO(bad << r.message());
    CHECK_FALSE(r.ok);
    CHECK(r.message().find("gpio.resync_after") != std::string::npos);
  }
}
