// Fault injection (sim/faults.hpp), the engine's defined reactions
// (docs/faults.md) and the fault campaign (sim/faults_campaign.hpp).
//
// Every run is the paper scenario with the campaign's engine configuration
// (campaign_engine_base). Runs are 600 s with the fault at t = 200 s unless
// said otherwise: 600 shots, so a reaction that happens on a few percent of
// the fault's shots still moves its counter many times.
#include <catch2/catch.hpp>
#include <cmath>
#include <string>

#include "qfusion/core/dmath.hpp"
#include "qfusion/hal/events.hpp"
#include "qfusion/sim/faults.hpp"
#include "qfusion/sim/faults_campaign.hpp"

using namespace qfusion;
using hal::ShotDecision;
using sim::FaultKind;

namespace {

constexpr double kDuration = 600.0;

sim::ScenarioConfig scenario(std::uint64_t seed, double duration = kDuration) {
  sim::ScenarioConfig sc{};
  sc.seed = seed;
  sc.duration_s = duration;
  return sc;
}

sim::FaultRunResult run(const std::string& spec, std::uint64_t seed = 1, double duration = kDuration) {
  const sim::ScenarioConfig sc = scenario(seed, duration);
  const core::EngineConfig ec = sim::engine_config(sc, sim::campaign_engine_base());
  if (spec.empty()) return sim::run_faulted(sc, ec, {});
  const sim::FaultParse p = sim::parse_faults(spec);
  REQUIRE(p.ok);
  return sim::run_faulted(sc, ec, p.faults);
}

// The run's recovery time against the fault-free run of the same seed.
double recovery(const sim::FaultRunResult& r, const sim::FaultRunResult& free, double t_end) {
  return sim::recovery_time(r.v_error, sim::growth_envelope(free.v_error), t_end);
}

// The checks every faulted run must pass (docs/faults.md, "never"): no
// NaN/inf anywhere, no undetected wrong fringe, every shot decided.
void check_sane(const sim::FaultRunResult& r) {
  REQUIRE(r.configured);
  CHECK(r.nonfinite == 0);
  CHECK(r.wrong == 0);
  CHECK(r.counters.shots_total() == r.shots);
  CHECK(r.injected > 0);
  const core::EngineCounters& c = r.counters;
  CHECK(c.classical_received == c.classical_accepted + c.classical_held_nonfinite + c.classical_held_range +
                                    c.classical_held_spike + c.classical_held_stuck + c.classical_dropped_time);
}

}  // namespace

TEST_CASE("fault specs parse with defaults, keys and several per string", "[faults][spec]") {
  const sim::FaultParse a = sim::parse_faults("classical.burst_loss@t=300,dur=2");
  REQUIRE(a.ok);
  REQUIRE(a.faults.size() == 1);
  CHECK(a.faults[0].kind == FaultKind::ClassicalBurstLoss);
  CHECK(a.faults[0].t_s == 300.0);
  CHECK(a.faults[0].dur_s == 2.0);

  const sim::FaultParse b = sim::parse_faults("readout.nan ; classical.spike@size=-3,rate=0.5 ;bus.off@dur=inf");
  REQUIRE(b.ok);
  REQUIRE(b.faults.size() == 3);
  CHECK(b.faults[0].rate == sim::kind_info(FaultKind::ReadoutNan).rate);
  CHECK(b.faults[1].size == -3.0);
  CHECK(b.faults[1].rate == 0.5);
  CHECK(std::isinf(b.faults[2].dur_s));

  // Every kind's canonical spec parses back to itself.
  for (int k = 0; k < static_cast<int>(FaultKind::kCount); ++k) {
    sim::FaultSpec f = sim::default_spec(static_cast<FaultKind>(k));
    f.t_s = 12.5;
    const sim::FaultParse p = sim::parse_faults(sim::to_spec(f));
    INFO(sim::to_spec(f));
    REQUIRE(p.ok);
    CHECK(p.faults[0].kind == f.kind);
    CHECK(p.faults[0].t_s == f.t_s);
    CHECK(p.faults[0].dur_s == f.dur_s);
    CHECK(p.faults[0].rate == f.rate);
    CHECK(p.faults[0].size == f.size);
  }
}

TEST_CASE("bad fault specs are refused with an error naming the problem", "[faults][spec]") {
  struct Bad {
    const char* spec;
    const char* says;
  };
  const Bad bad[] = {
      {"classical.nope", "unknown fault 'classical.nope'"},
      {"classical.loss@", "nothing after '@'"},
      {"classical.loss@t", "expected key=value"},
      {"classical.loss@speed=3", "unknown key 'speed'"},
      {"classical.loss@t=abc", "t=abc is not a finite number"},
      {"classical.loss@t=nan", "is not a finite number"},
      {"classical.loss@rate=1.5", "rate must be a probability"},
      {"classical.loss@t=-1", "t must be >= 0"},
      {"classical.loss@dur=0", "dur must be > 0"},
      {"atom.collapse@size=2", "size (atom-number factor) must be in (0, 1)"},
      {"readout.range@size=0.5", "outside the fringe"},
      {"time.backwards@dur=inf", "dur must be finite"},
      {"trigger.spurious@rate=1000", "edges per second"},
      {"classical.loss;;bus.off", "empty fault spec"},
  };
  for (const Bad& b : bad) {
    const sim::FaultParse p = sim::parse_faults(b.spec);
    INFO(b.spec << " -> " << p.error);
    CHECK_FALSE(p.ok);
    CHECK(p.error.find(b.says) != std::string::npos);
  }
}

TEST_CASE("the injector without faults passes the scenario through unchanged", "[faults]") {
  sim::Scenario a(scenario(3, 50.0));
  sim::Scenario b(scenario(3, 50.0));
  sim::FaultInjector inj(b, {});
  hal::InputEvent ea{}, eb{};
  std::uint64_t n = 0;
  for (;;) {
    const bool ga = a.next(ea);
    const bool gb = inj.next(eb);
    REQUIRE(ga == gb);
    if (!ga) break;
    REQUIRE(ea.kind == eb.kind);
    switch (ea.kind) {
      case hal::InputEvent::Kind::Classical:
        REQUIRE(ea.classical.t == eb.classical.t);
        REQUIRE(ea.classical.accel == eb.classical.accel);
        REQUIRE(ea.classical.seq == eb.classical.seq);
        break;
      case hal::InputEvent::Kind::Trigger:
        REQUIRE(ea.trigger.t == eb.trigger.t);
        REQUIRE(ea.trigger.seq == eb.trigger.seq);
        break;
      case hal::InputEvent::Kind::Readout:
        REQUIRE(ea.readout.t_rx == eb.readout.t_rx);
        REQUIRE(ea.readout.signal == eb.readout.signal);
        break;
    }
    ++n;
  }
  CHECK(n > 10000);
}

TEST_CASE("each fault has its defined reaction and recovers", "[faults][reaction]") {
  const sim::FaultRunResult free = run("");
  REQUIRE(free.wrong == 0);
  REQUIRE(free.nonfinite == 0);
  const core::EngineCounters& f0 = free.counters;

  struct Case {
    const char* spec;
    bool (*reacted)(const core::EngineCounters& c, const core::EngineCounters& free);
  };
  // Each reaction: the counter docs/faults.md names for the fault moved
  // (relative to the fault-free run where the fault-free run has some too).
  const Case cases[] = {
      {"classical.loss@t=200", [](const auto& c, const auto&) { return c.classical_seq_gaps > 100; }},
      {"classical.burst_loss@t=200",
       [](const auto& c, const auto&) { return c.classical_time_gaps >= 1 && c.classical_seq_gaps >= 390; }},
      {"classical.duplicate@t=200", [](const auto& c, const auto&) { return c.classical_dropped_time > 100; }},
      {"classical.reorder@t=200",
       [](const auto& c, const auto&) { return c.classical_dropped_time > 100 && c.classical_seq_gaps > 100; }},
      {"classical.stuck@t=200", [](const auto& c, const auto&) { return c.classical_held_stuck > 900; }},
      {"classical.spike@t=200", [](const auto& c, const auto&) { return c.classical_held_spike > 60; }},
      {"classical.saturation@t=200", [](const auto& c, const auto&) { return c.classical_saturated > 100; }},
      {"trigger.missing@t=200",
       [](const auto& c, const auto& f) { return c.readouts_no_trigger > f.readouts_no_trigger + 3; }},
      {"trigger.spurious@t=200",
       [](const auto& c, const auto& f) {
         return c.shot_count(ShotDecision::MissingReadout) + c.trigger_glitches >
                f.shot_count(ShotDecision::MissingReadout) + f.trigger_glitches + 5;
       }},
      {"readout.missing@t=200",
       [](const auto& c, const auto& f) {
         return c.shot_count(ShotDecision::MissingReadout) > f.shot_count(ShotDecision::MissingReadout) + 3;
       }},
      {"readout.late@t=200", [](const auto& c, const auto&) { return c.readouts_late > 3; }},
      {"readout.range@t=200",
       [](const auto& c, const auto&) { return c.shot_count(ShotDecision::RejectedBadReadout) > 3; }},
      {"readout.nan@t=200",
       [](const auto& c, const auto&) { return c.shot_count(ShotDecision::RejectedBadReadout) > 3; }},
      {"atom.contrast_loss@t=200",
       [](const auto& c, const auto& f) {
         return c.shot_count(ShotDecision::RejectedResidual) > f.shot_count(ShotDecision::RejectedResidual) + 3;
       }},
      {"time.backwards@t=200",
       [](const auto& c, const auto&) { return c.classical_dropped_time > 100 && c.classical_time_gaps >= 1; }},
      {"bus.off@t=200",
       [](const auto& c, const auto& f) {
         return c.classical_time_gaps >= 1 &&
                c.shot_count(ShotDecision::MissingReadout) >= f.shot_count(ShotDecision::MissingReadout) + 4;
       }},
      // A bias step below classical.max_jump: refused, then re-acquired by
      // the bias search.
      {"classical.bias_step@t=200",
       [](const auto& c, const auto&) { return c.fringe_reacquisitions >= 1 && c.shots_suspect_prior == 0; }},
      // Above it: seen as a classical step, the bias moved by it.
      {"classical.bias_step@t=200,size=0.3",
       [](const auto& c, const auto&) { return c.classical_steps == 1 && c.fringe_reacquisitions == 1; }},
      // Reactions with no counter of their own: a jittered trigger, fewer
      // atoms (de-weighted by the atom number) and a small scale step are
      // inside the noise model; the run must merely stay sane.
      {"trigger.jitter@t=200", [](const auto&, const auto&) { return true; }},
      {"atom.collapse@t=200", [](const auto&, const auto&) { return true; }},
      {"classical.scale_step@t=200", [](const auto&, const auto&) { return true; }},
  };
  for (const Case& k : cases) {
    INFO(k.spec);
    const sim::FaultRunResult r = run(k.spec);
    check_sane(r);
    CHECK(k.reacted(r.counters, f0));
    const sim::FaultParse p = sim::parse_faults(k.spec);
    const sim::FaultKindInfo& info = sim::kind_info(p.faults[0].kind);
    const double t_end = info.transient ? p.faults[0].end_s() : p.faults[0].t_s;
    // Goal: back within 2x of the fault-free growth envelope within 60 s.
    if (p.faults[0].kind != FaultKind::ClassicalScaleStep) CHECK(recovery(r, free, t_end) <= 60.0);
  }
}

TEST_CASE("faults combine: all at once stay sane and each one acts", "[faults][combine]") {
  std::string spec;
  double t = 100.0;
  for (int k = 0; k < static_cast<int>(FaultKind::kCount); ++k) {
    sim::FaultSpec f = sim::default_spec(static_cast<FaultKind>(k));
    if (f.kind == FaultKind::ClassicalBiasStep || f.kind == FaultKind::ClassicalScaleStep) continue;
    f.t_s = t;
    t += 15.0;
    if (!spec.empty()) spec += ";";
    spec += sim::to_spec(f);
  }
  const sim::ScenarioConfig sc = scenario(5);
  const sim::FaultParse p = sim::parse_faults(spec);
  REQUIRE(p.ok);
  sim::Scenario scen(sc);
  sim::FaultInjector inj(scen, p.faults);
  hal::InputEvent ev{};
  while (inj.next(ev)) {
  }
  for (std::size_t i = 0; i < inj.activity().size(); ++i) {
    INFO(sim::kind_info(p.faults[i].kind).name);
    CHECK(inj.activity()[i].touched > 0);
  }
  const sim::FaultRunResult r = sim::run_faulted(sc, sim::engine_config(sc, sim::campaign_engine_base()), p.faults);
  check_sane(r);
}

// Faults at the edges of their ranges (every sample, forever, absurd sizes):
// the engine must still end every run with finite outputs and every shot
// decided. Wrong fringes are allowed here (a 49 % scale step or 99 ms of
// trigger jitter can fool any single-shot test; docs/faults.md, Limits).
TEST_CASE("extreme faults never produce NaN or inf and never hang", "[faults][extreme]") {
  const char* specs[] = {
      "time.backwards@t=100,dur=100,size=10000", "trigger.spurious@t=100,rate=100,dur=100",
      "readout.late@t=100,size=100,rate=1",       "bus.off@t=100,dur=inf",
      "classical.spike@t=100,size=1e6,rate=1",     "classical.saturation@t=100,size=1e-6,dur=inf",
      "classical.loss@t=100,rate=1,dur=100",       "readout.range@size=1e6,rate=1,dur=inf",
      "atom.collapse@size=1e-9,dur=inf",           "classical.bias_step@size=1e6",
      "classical.scale_step@size=0.49",            "classical.reorder@rate=1,dur=inf",
      "classical.duplicate@rate=1,dur=inf",        "trigger.jitter@size=0.099,dur=inf",
      "readout.nan@rate=1,dur=inf;trigger.missing@t=50,rate=1,dur=20;atom.contrast_loss@size=0.01,dur=inf",
  };
  for (const char* spec : specs) {
    INFO(spec);
    const sim::FaultRunResult r = run(spec, 2, 300.0);
    REQUIRE(r.configured);
    CHECK(r.nonfinite == 0);
    CHECK(r.counters.shots_total() == r.shots);
    CHECK(r.v_error.size() == 301);
    for (double e : r.v_error) REQUIRE(std::isfinite(e));
  }
}

TEST_CASE("the campaign is deterministic and independent of the thread count", "[faults][campaign]") {
  sim::CampaignConfig cfg{};
  cfg.scenario = scenario(1, 400.0);
  cfg.engine = sim::campaign_engine_base();
  cfg.rows = sim::default_campaign_rows(150.0);
  cfg.seeds = {7, 8};
  cfg.threads = 1;
  const sim::CampaignResult a = sim::run_campaign(cfg);
  cfg.threads = 3;
  const sim::CampaignResult b = sim::run_campaign(cfg);
  REQUIRE(a.rows.size() == b.rows.size());
  for (std::size_t i = 0; i < a.rows.size(); ++i) {
    INFO(a.rows[i].name);
    CHECK(a.rows[i].detections == b.rows[i].detections);
    CHECK(a.rows[i].rejected == b.rows[i].rejected);
    CHECK(a.rows[i].wrong == b.rows[i].wrong);
    CHECK(a.rows[i].peak_dv == b.rows[i].peak_dv);
    CHECK(a.rows[i].final_ratio == b.rows[i].final_ratio);
    CHECK(a.rows[i].recovery_s == b.rows[i].recovery_s);
  }
  CHECK(a.shots == b.shots);
}

// The campaign's goals on a reduced campaign: every kind, 3 seeds x 1500 s
// (63 runs, 6.3e4 shots). The goals are absolute (0 wrong fringes, 0 NaN,
// recovery <= 60 s after every transient fault), so they need no tolerance;
// the full campaign (scripts/fault_campaign.sh) checks them on 1e6 shots.
TEST_CASE("a reduced fault campaign meets the goals", "[faults][campaign]") {
  sim::CampaignConfig cfg{};
  cfg.scenario = scenario(1, 1500.0);
  cfg.engine = sim::campaign_engine_base();
  cfg.rows = sim::default_campaign_rows(300.0);
  cfg.seeds = {11, 12, 13};
  const sim::CampaignResult r = sim::run_campaign(cfg);
  CHECK(r.wrong == 0);
  CHECK(r.free_wrong == 0);
  CHECK(r.nonfinite == 0);
  CHECK(r.worst_recovery_s <= 60.0);
  CHECK(r.shots >= 63u * 1490u);
  for (const sim::CampaignRow& row : r.rows) {
    INFO(row.name);
    CHECK(row.wrong == 0);
    if (row.transient) CHECK(row.recovery_s <= 60.0);
  }
}

TEST_CASE("the health level summarises the flags, worst first", "[faults][health]") {
  using namespace hal::fused_flags;
  CHECK(core::health_of(kBiasConverged) == core::Health::Ok);
  CHECK(core::health_of(0) == core::Health::Degraded);
  CHECK(core::health_of(kBiasConverged | kClassicalSuspect) == core::Health::Degraded);
  CHECK(core::health_of(kBiasConverged | kReacquiring) == core::Health::ClassicalOnly);
  CHECK(core::health_of(kBiasConverged | kNoQuantumAiding) == core::Health::ClassicalOnly);
  CHECK(core::health_of(kBiasConverged | kNoQuantumAiding | kHeld) == core::Health::Fault);
  CHECK(core::health_of(kClassicalGap) == core::Health::Fault);
  CHECK(core::health_of(kClassicalSaturated) == core::Health::Fault);
}
