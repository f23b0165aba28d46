// The scenario backend: event order and counts, determinism, stream
// independence, exposed truth, engine configuration, validation.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "qfusion/core/config.hpp"
#include "qfusion/sim/clock.hpp"
#include "qfusion/sim/scenario.hpp"
#include "expect_abort.hpp"

using namespace qfusion;
using sim::Scenario;
using sim::ScenarioConfig;
using Kind = hal::InputEvent::Kind;

namespace {


std::vector<hal::InputEvent> drain(Scenario& sc) {
  std::vector<hal::InputEvent> v;
  hal::InputEvent e{};
  while (sc.next(e)) v.push_back(e);
  return v;
}

bool same_event(const hal::InputEvent& a, const hal::InputEvent& b) {
  if (a.kind != b.kind) return false;
  switch (a.kind) {
    case Kind::Classical:
      return a.classical.t == b.classical.t && a.classical.seq == b.classical.seq &&
             std::memcmp(&a.classical.accel, &b.classical.accel, sizeof(double)) == 0 &&
             a.classical.status == b.classical.status;
    case Kind::Trigger: return a.trigger.t == b.trigger.t && a.trigger.seq == b.trigger.seq;
    case Kind::Readout:
      return a.readout.t_rx == b.readout.t_rx && a.readout.seq == b.readout.seq &&
             a.readout.channel == b.readout.channel &&
             std::memcmp(&a.readout.signal, &b.readout.signal, sizeof(double)) == 0;
  }
  return false;
}

int kind_rank(Kind k) { return k == Kind::Classical ? 0 : (k == Kind::Trigger ? 1 : 2); }

}  // namespace

TEST_CASE("virtual clock is monotonic", "[sim][scenario]") {
  sim::VirtualClock c(100);
  CHECK(c.now() == 100);
  CHECK(c.advance_to(50) == 100);
  CHECK(c.advance_to(150) == 150);
  CHECK(c.advance_by(-5) == 150);
  CHECK(c.advance_by(10) == 160);
  c.reset(0);
  const hal::Clock& base = c;
  CHECK(base.now() == 0);
}

TEST_CASE("events come in time order with the documented counts and timing", "[sim][scenario]") {
  ScenarioConfig cfg{};
  cfg.duration_s = 60.0;
  cfg.t_start_ns = 7'000'000'000;
  cfg.atom.atom.channels = GENERATE(1, 2);
  Scenario sc(cfg);
  const auto ev = drain(sc);
  std::uint64_t nc = 0, nt = 0, nr = 0;
  for (std::size_t i = 0; i < ev.size(); ++i) {
    if (i > 0) {
      const hal::TimeNs t0 = event_time(ev[i - 1]), t1 = event_time(ev[i]);
      REQUIRE(t1 >= t0);
      if (t1 == t0) REQUIRE(kind_rank(ev[i].kind) >= kind_rank(ev[i - 1].kind));
    }
    switch (ev[i].kind) {
      case Kind::Classical:
        REQUIRE(ev[i].classical.seq == nc);
        REQUIRE(ev[i].classical.t == cfg.t_start_ns + static_cast<hal::TimeNs>(nc) * 5'000'000);
        ++nc;
        break;
      case Kind::Trigger:
        REQUIRE(ev[i].trigger.seq == nt);
        REQUIRE(ev[i].trigger.t == cfg.t_start_ns + static_cast<hal::TimeNs>(nt) * 1'000'000'000 + 1'300'000);
        ++nt;
        break;
      case Kind::Readout: {
        const auto& r = ev[i].readout;
        REQUIRE(r.seq == nr / static_cast<std::uint64_t>(cfg.atom.atom.channels));
        REQUIRE(r.channel == nr % static_cast<std::uint64_t>(cfg.atom.atom.channels));
        REQUIRE(r.t_rx == sc.trigger_time(r.seq) + 2'000'000 + 20'000'000);
        REQUIRE(r.atoms == 10000.0);
        REQUIRE(std::abs(r.signal) <= 1.0);
        ++nr;
        break;
      }
    }
  }
  CHECK(nc == 12001);  // samples at 0, 5 ms, ..., 60 s
  CHECK(nt == 60);
  CHECK(nr == 60u * static_cast<std::uint64_t>(cfg.atom.atom.channels));
  CHECK(sc.classical_total() == nc);
  CHECK(sc.shots_total() == nt);
  CHECK(sc.clock().now() == cfg.t_start_ns + 60'000'000'000);
  CHECK(sc.progress() == 1.0);
}

TEST_CASE("ties are broken classical, then trigger, then readout", "[sim][scenario]") {
  ScenarioConfig cfg{};
  cfg.duration_s = 5.0;
  cfg.atom.trigger_offset_s = 0.0;          // trigger n coincides with a classical sample
  cfg.atom.readout_latency_s = 1.0 - 2e-3;  // readout n coincides with sample and trigger n + 1
  Scenario sc(cfg);
  const auto ev = drain(sc);
  int triples = 0;
  for (std::size_t i = 0; i + 2 < ev.size(); ++i) {
    if (ev[i].kind == Kind::Classical && ev[i + 1].kind == Kind::Trigger && ev[i + 2].kind == Kind::Readout &&
        event_time(ev[i]) == event_time(ev[i + 1]) && event_time(ev[i + 1]) == event_time(ev[i + 2])) {
      ++triples;
    }
  }
  // Readouts of shots 0..3 land on triggers 1..4 and their classical samples;
  // shot 4's readout (at t_end = 5 s) has no trigger beside it.
  CHECK(triples == 4);
}

TEST_CASE("same config gives the same events bit for bit, streams are independent", "[sim][scenario]") {
  ScenarioConfig cfg{};
  cfg.duration_s = 30.0;
  Scenario a(cfg), b(cfg);
  const auto ea = drain(a), eb = drain(b);
  REQUIRE(ea.size() == eb.size());
  for (std::size_t i = 0; i < ea.size(); ++i) REQUIRE(same_event(ea[i], eb[i]));

  // Another run index changes everything.
  ScenarioConfig other = cfg;
  other.run_index = 1;
  Scenario c(other);
  const auto ec = drain(c);
  int same_classical = 0;
  for (std::size_t i = 0; i < ec.size(); ++i) {
    if (ec[i].kind == Kind::Classical && same_event(ea[i], ec[i])) ++same_classical;
  }
  CHECK(same_classical == 0);

  // Changing the atom noise model touches only the atom stream: classical
  // samples (truth + classical noise + bias streams) stay identical.
  ScenarioConfig det = cfg;
  det.atom.noise.model = core::QuantumNoise::Projection;
  det.atom.atom.channels = 2;
  Scenario d(det);
  const auto ed = drain(d);
  std::vector<hal::InputEvent> ca, cd;
  for (const auto& e : ea) {
    if (e.kind == Kind::Classical) ca.push_back(e);
  }
  for (const auto& e : ed) {
    if (e.kind == Kind::Classical) cd.push_back(e);
  }
  REQUIRE(ca.size() == cd.size());
  for (std::size_t i = 0; i < ca.size(); ++i) REQUIRE(same_event(ca[i], cd[i]));
}

TEST_CASE("truth behind each classical sample and each shot", "[sim][scenario]") {
  ScenarioConfig cfg{};
  cfg.duration_s = 120.0;
  cfg.atom.atom.channels = 2;
  Scenario sc(cfg);
  hal::InputEvent e{};
  int shots = 0;
  double max_mid_diff = 0.0;
  sim::ClassicalTruth prev{};
  bool have_prev = false;
  std::vector<sim::ClassicalTruth> before_trigger;
  while (sc.next(e)) {
    if (e.kind == Kind::Classical) {
      const sim::ClassicalTruth& ct = sc.last_classical();
      REQUIRE(ct.t == e.classical.t);
      REQUIRE(ct.seq == e.classical.seq);
      REQUIRE(ct.accel == e.classical.accel);
      // a_c = a + bias + w with w ~ 1.4e-3: a 10 sigma bound.
      REQUIRE(std::abs(ct.accel - ct.a - ct.bias) < 0.014);
      if (have_prev) {
        // v advances by about the trapezoid of a (Hermite adds h^2 (j0-j1)/12).
        const double dv = ct.v - prev.v;
        REQUIRE(std::abs(dv - 0.005 * (ct.a + prev.a) / 2.0) < 1e-6);
      }
      prev = ct;
      have_prev = true;
    } else if (e.kind == Kind::Trigger) {
      before_trigger.push_back(prev);
    } else if (e.kind == Kind::Readout) {
      const sim::ShotTruth* st = sc.shot_truth(e.readout.seq);
      REQUIRE(st != nullptr);
      REQUIRE(st->seq == e.readout.seq);
      REQUIRE(st->t_readout == e.readout.t_rx);
      const sim::ChannelTruth& ch = st->ch[e.readout.channel];
      REQUIRE(ch.signal == e.readout.signal);
      // The truth (s, n) reproduces its candidate through core's inverse, and
      // that candidate is within the noise of a_eff (fringe period 0.39).
      const core::AtomModel& m = sc.atom_sensor().model(e.readout.channel);
      REQUIRE(m.accel(m.theta(ch.signal), ch.branch, ch.n) == ch.a_candidate);
      REQUIRE(std::abs(ch.a_candidate - st->a_eff) < 0.1);
      REQUIRE(ch.phase == Approx(m.scale() * st->a_eff + m.phi0()).epsilon(1e-15));
      if (e.readout.channel == 0) {
        ++shots;
        // a_eff is a 2 ms average centred 1 ms after the trigger; the last
        // classical sample before the trigger is 2.3 ms before the centre, so
        // a_eff - a = jerk * 2.3 ms + the integral of the jerk's random walk
        // (sd sqrt(q d^3/3) = 6.4e-5 m/s^2 for d = 2.3 ms, q = 4 w^3); 5e-4 is
        // ~7 sd, while the jerk term itself is ~1.4e-3 rms.
        const sim::ClassicalTruth& b = before_trigger.at(e.readout.seq);
        max_mid_diff = std::max(max_mid_diff, std::abs(st->a_eff - b.a - b.jerk * 2.3e-3));
      }
    }
  }
  CHECK(shots == 120);
  CHECK(max_mid_diff < 5e-4);
  CHECK(sc.shot_truth(0) == nullptr);  // older than the history
  CHECK(sc.shot_truth(1000) == nullptr);
}

TEST_CASE("engine configuration mirrors the scenario", "[sim][scenario]") {
  ScenarioConfig cfg{};
  cfg.atom.atom.channels = 2;
  cfg.atom.atom.contrast = 0.8;
  cfg.atom.atom.offset = 0.1;
  cfg.atom.noise.model = core::QuantumNoise::Detection;
  cfg.atom.noise.detection_sigma = 0.02;
  cfg.atom.noise.sigma_choice = core::SigmaChoice::Paper;
  cfg.classical.gm_tau_s = 1234.0;
  cfg.classical.quantisation = 1e-3;
  const core::EngineConfig ec = sim::engine_config(cfg, core::paper_config());
  CHECK(ec.mode == core::Mode::Paper);
  CHECK(ec.atom.channels == 2);
  CHECK(ec.atom.phi0_rad[1] == cfg.atom.atom.phi0_rad[1]);
  CHECK(ec.atom.contrast == 0.8);
  CHECK(ec.atom.offset == 0.1);
  CHECK(ec.quantum.model == core::QuantumNoise::Detection);
  CHECK(ec.quantum.detection_sigma == 0.02);
  CHECK(ec.quantum.sigma_choice == core::SigmaChoice::Paper);
  CHECK(ec.filter.gm_tau_s == 1234.0);
  CHECK(ec.classical.white_sigma == Approx(std::sqrt(1.4e-3 * 1.4e-3 + 1e-6 / 12.0)).epsilon(1e-15));
  CHECK(core::validate(ec).ok);
  CHECK(core::validate(sim::engine_config(ScenarioConfig{})).ok);
}

TEST_CASE("invalid scenario configurations name the field", "[sim][scenario]") {
  auto field_of = [](const ScenarioConfig& c) { return std::string(sim::validate(c).field); };
  CHECK(sim::validate(ScenarioConfig{}).ok);
  ScenarioConfig c{};
  c.duration_s = -1.0;
  CHECK(field_of(c) == "duration_s");
  c = {};
  c.duration_s = std::nan("");
  CHECK(field_of(c) == "duration_s");
  c = {};
  c.atom.atom.channels = 3;
  CHECK(field_of(c) == "atom.channels");
  c = {};
  c.atom.window_substeps = 6;
  CHECK(field_of(c) == "atom.window_substeps");
  c = {};
  c.truth.corner_hz = 50.0;
  CHECK(field_of(c) == "truth.corner_hz");
  c = {};
  c.atom.trigger_offset_s = 0.999;
  CHECK(field_of(c) == "atom.trigger_offset_s");
  c = {};
  c.atom.noise.model = core::QuantumNoise::Projection;
  c.atom.atom.offset = 0.2;
  CHECK(field_of(c) == "atom.contrast");
  c = {};
  c.classical.gm_tau_s = 0.0;
  CHECK(field_of(c) == "classical.gm_tau_s");
  // Programs validate() first; a scenario built from an invalid
  // configuration anyway aborts with the field and rule.
  const auto bad = test::run_expecting_abort([&] { const Scenario s(c); });
  CHECK(bad.aborted);
  CHECK(bad.stderr_text.find("scenario config: classical.gm_tau_s must be") != std::string::npos);
}

TEST_CASE("a custom truth profile drives the scenario, odd durations", "[sim][scenario]") {
  ScenarioConfig cfg{};
  cfg.duration_s = 10.0025;  // not a multiple of 5 ms
  cfg.t_start_ns = 3;
  sim::SineTruthConfig sine{};
  sine.amplitude = 0.5;
  Scenario sc(cfg, std::make_unique<sim::SineTruth>(sine, cfg.t_start_ns));
  const auto ev = drain(sc);
  std::uint64_t nc = 0;
  for (const auto& e : ev) nc += e.kind == Kind::Classical ? 1 : 0;
  CHECK(nc == 2001);  // 0 .. 10.000 s
  CHECK(sc.shots_total() == 10);
  const auto late = test::run_expecting_abort([&] { const Scenario s(cfg, std::make_unique<sim::SineTruth>(sine, 0)); });
  CHECK(late.aborted);
  CHECK(late.stderr_text.find("Scenario: truth must start at t_start_ns") != std::string::npos);
}
