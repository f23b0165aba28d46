// The phase spread that gates the fringe estimate (phase_diversity.hpp),
// and what it prevents: on a still platform the fringe offset and the bias
// are one direction, and tracking the fringe there walks into wrong fringes.
#include <catch2/catch.hpp>

#include <cmath>

#include "engine_helpers.hpp"
#include "qfusion/core/engine.hpp"
#include "qfusion/core/phase_diversity.hpp"
#include "recording_sink.hpp"
#include "rng.hpp"

using namespace qfusion::core;
using namespace qfusion::testsupport;
namespace hal = qfusion::hal;

TEST_CASE("phase diversity: one phase is held, phases over many fringes are not", "[fringe]") {
  Rng rng(5);
  PhaseDiversity still, wide, narrow, spread;
  for (int k = 0; k < 200; ++k) {
    still.add(1.3);
    wide.add(rng.uniform(0.0, 200.0));
    narrow.add(1.3 + 0.2 * rng.normal());  // R = e^{-0.02} = 0.98
    spread.add(1.3 + 1.0 * rng.normal());  // R = e^{-0.5} = 0.61
    if (k + 1 < PhaseDiversity::kMinShots) CHECK_FALSE(wide.diverse());
  }
  CHECK_FALSE(still.diverse());
  CHECK(still.concentration() == Approx(1.0));
  CHECK(wide.diverse());
  CHECK_FALSE(narrow.diverse());
  // EWMA over 32: R has a spread of ~0.1 around 0.61, far below 0.9.
  CHECK(spread.diverse());
  PhaseDiversity nan;
  for (int k = 0; k < 20; ++k) nan.add(std::nan(""));
  CHECK(nan.count() == 0);
}

TEST_CASE("a still platform keeps every accepted fringe right with the fringe estimate on", "[fringe][engine]") {
  // 3000 shots at rest (the truth a constant, mid-fringe), the default
  // qfusion configuration: the fringe estimate is held on every shot once
  // 8 are in, and no accepted shot lands on a wrong fringe (a wrong fringe
  // is 2 pi / (k_eff T^2) = 0.39 m/s^2 off; the bound 0.05 is 80 sigma_q).
  GenConfig g = clean_gen(3000.0, 21);
  g.amp = 0.0;
  const Generated gen = generate(g);
  RecordingSink sink;
  Engine e(EngineConfig{}, sink);
  for (const hal::InputEvent& ev : gen.events) e.on_event(ev);
  e.flush();
  REQUIRE(sink.shots.size() == gen.shots.size());
  std::size_t accepted = 0, wrong = 0;
  for (std::size_t k = 0; k < sink.shots.size(); ++k) {
    const hal::ShotStatus& s = sink.shots[k];
    if (s.decision != hal::ShotDecision::Accepted) continue;
    ++accepted;
    if (std::fabs(s.a_quantum - gen.shots[k].a_window) > 0.05) ++wrong;
  }
  INFO("accepted " << accepted << ", wrong " << wrong << ", held " << e.counters().fringe_held_static);
  CHECK(accepted > 2700);
  CHECK(wrong == 0);
  CHECK(e.counters().fringe_held_static + PhaseDiversity::kMinShots >= accepted - 10);
}
