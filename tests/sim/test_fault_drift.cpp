// The fringe drift faults (atom.contrast_drift, atom.offset_drift;
// docs/faults.md): their specs, and the readings they deliver, compared
// numerically with the same scenario's undisturbed readings.
#include <catch2/catch.hpp>
#include <cmath>
#include <string>
#include <vector>

#include "qfusion/hal/events.hpp"
#include "qfusion/sim/faults.hpp"

using namespace qfusion;
using sim::FaultKind;

namespace {

struct Pair {
  double t_rel = 0.0;   // readout time after the run start [s]
  double clean = 0.0;   // the scenario's signal
  double faulty = 0.0;  // what the injector delivered
};

// The readouts of one scenario with and without the faults, side by side
// (the drifts only change signals, so the two streams pair one to one).
std::vector<Pair> paired_readouts(const std::string& spec, double offset) {
  sim::ScenarioConfig sc{};
  sc.seed = 4;
  sc.duration_s = 400.0;
  sc.atom.atom.offset = offset;
  sc.atom.atom.contrast = 0.9;
  const sim::FaultParse p = sim::parse_faults(spec);
  REQUIRE(p.ok);
  sim::Scenario a(sc);
  sim::Scenario b(sc);
  sim::FaultInjector inj(b, p.faults);
  std::vector<Pair> out;
  hal::InputEvent ea{}, eb{};
  while (a.next(ea)) {
    REQUIRE(inj.next(eb));
    REQUIRE(ea.kind == eb.kind);
    if (ea.kind != hal::InputEvent::Kind::Readout) continue;
    REQUIRE(ea.readout.t_rx == eb.readout.t_rx);
    out.push_back({static_cast<double>(ea.readout.t_rx - a.t_start()) * 1e-9, ea.readout.signal, eb.readout.signal});
  }
  CHECK_FALSE(inj.next(eb));
  return out;
}

}  // namespace

TEST_CASE("drift fault specs: defaults, ranges and a finite ramp", "[faults][spec][drift]") {
  const sim::FaultParse a = sim::parse_faults("atom.contrast_drift@t=100;atom.offset_drift@size=-0.1,dur=500");
  REQUIRE(a.ok);
  REQUIRE(a.faults.size() == 2);
  CHECK(a.faults[0].kind == FaultKind::ContrastDrift);
  CHECK(a.faults[0].size == 0.6);
  CHECK(a.faults[0].dur_s == 1000.0);
  CHECK(a.faults[1].kind == FaultKind::OffsetDrift);
  CHECK(a.faults[1].size == -0.1);
  CHECK(a.faults[1].dur_s == 500.0);
  CHECK(sim::kind_info(FaultKind::OffsetDrift).size == 0.1);
  CHECK_FALSE(sim::kind_info(FaultKind::ContrastDrift).transient);
  CHECK_FALSE(sim::kind_info(FaultKind::OffsetDrift).transient);

  const char* bad[][2] = {
      {"atom.contrast_drift@size=1.5", "size (contrast factor) must be in (0, 1)"},
      {"atom.contrast_drift@size=0", "size (contrast factor) must be in (0, 1)"},
      {"atom.contrast_drift@dur=inf", "dur (the ramp) must be finite"},
      {"atom.offset_drift@size=0", "size must be non-zero, in [-1, 1]"},
      {"atom.offset_drift@size=-1.5", "size must be non-zero, in [-1, 1]"},
      {"atom.offset_drift@dur=inf", "dur (the ramp) must be finite"},
  };
  for (const auto& b : bad) {
    const sim::FaultParse p = sim::parse_faults(b[0]);
    INFO(b[0] << " -> " << p.error);
    CHECK_FALSE(p.ok);
    CHECK(p.error.find(b[1]) != std::string::npos);
  }
}

// Contrast 1 -> 0.6 over [100 s, 300 s], about the fringe offset 0.05:
// S' - o = c(t) (S - o), c = 1 before 100 s, 0.8 at 200 s, 0.6 from 300 s.
TEST_CASE("contrast drift scales the fringe about its offset along the ramp", "[faults][drift]") {
  const double o = 0.05;
  const std::vector<Pair> rs = paired_readouts("atom.contrast_drift@t=100,dur=200,size=0.6", o);
  REQUIRE(rs.size() > 390);
  int checked = 0, spot = 0;
  for (const Pair& r : rs) {
    const double c = r.t_rel <= 100.0 ? 1.0 : r.t_rel >= 300.0 ? 0.6 : 1.0 - 0.4 * (r.t_rel - 100.0) / 200.0;
    INFO("t = " << r.t_rel << " S = " << r.clean << " S' = " << r.faulty);
    REQUIRE(r.faulty == Approx(o + c * (r.clean - o)).margin(1e-12));
    ++checked;
    // Spot values, read off the ramp by hand (c changes 0.002 per second,
    // so within 0.5 s of the time the factor is within 0.001 of the value).
    if (std::fabs(r.clean - o) < 0.2) continue;
    const double implied = (r.faulty - o) / (r.clean - o);
    const struct {
      double t, c;
    } marks[] = {{50.0, 1.0}, {200.0, 0.8}, {250.0, 0.7}, {350.0, 0.6}};
    for (const auto& m : marks) {
      if (std::fabs(r.t_rel - m.t) > 0.5) continue;
      CHECK(implied == Approx(m.c).margin(1.01e-3));
      ++spot;
    }
  }
  CHECK(checked == static_cast<int>(rs.size()));
  CHECK(spot >= 2);
}

// Offset 0 -> -0.1 over [100 s, 300 s]: S' = S + o(t), o = 0, -0.05 at
// 200 s, -0.1 from 300 s on.
TEST_CASE("offset drift adds a ramp to every reading and then holds it", "[faults][drift]") {
  const std::vector<Pair> rs = paired_readouts("atom.offset_drift@t=100,dur=200,size=-0.1", 0.0);
  REQUIRE(rs.size() > 390);
  int before = 0, ramp = 0, after = 0;
  for (const Pair& r : rs) {
    const double d = r.faulty - r.clean;
    INFO("t = " << r.t_rel << " S = " << r.clean << " S' = " << r.faulty);
    if (r.t_rel <= 100.0) {
      REQUIRE(d == 0.0);
      ++before;
    } else if (r.t_rel >= 300.0) {
      REQUIRE(d == Approx(-0.1).margin(1e-12));
      ++after;
    } else {
      REQUIRE(d == Approx(-0.1 * (r.t_rel - 100.0) / 200.0).margin(1e-12));
      ++ramp;
    }
    if (std::fabs(r.t_rel - 200.0) <= 0.5) CHECK(d == Approx(-0.05).margin(2.6e-4));  // 5e-4 per second
  }
  CHECK(before > 90);
  CHECK(ramp > 190);
  CHECK(after > 90);
}
