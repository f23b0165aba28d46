// The classical sensor at another rate: the noise density kept, the engine
// configuration following the rate, --classical-rate over a study, and the
// vibration study's fast cases.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "qfusion/sim/montecarlo.hpp"
#include "qfusion/sim/profiles.hpp"
#include "qfusion/sim/scenario.hpp"

using namespace qfusion;

namespace {
constexpr double kPi = 3.14159265358979323846;
}

TEST_CASE("classical rate: the white noise keeps its density at every rate", "[sim][classical][rate]") {
  // Readings minus what was sampled, with no bias: the white noise alone.
  // N = 20000 samples at each rate; the sample variance of N Gaussians has a
  // relative sigma sqrt(2 / (N - 1)) = 1 % (chi-square with N - 1 degrees of
  // freedom), so sigma^2 / rate (the density) must match the 200 Hz
  // sensor's to 5 %.
  const sim::ClassicalSensorConfig ref{};
  const double density = ref.white_sigma * ref.white_sigma / ref.rate_hz;
  for (double rate : {100.0, 1000.0, 4000.0}) {
    sim::ScenarioConfig sc{};
    set_classical_rate(sc.classical, rate);
    CHECK(sc.classical.rate_hz == rate);
    CHECK(sc.classical.white_sigma == Approx(ref.white_sigma * std::sqrt(rate / 200.0)).epsilon(1e-15));
    constexpr int kN = 20000;
    sc.duration_s = (kN - 1) / rate;
    sc.classical.const_bias = 0.0;
    sc.classical.gm_sigma = 0.0;
    sim::Scenario run(sc);
    double s1 = 0.0, s2 = 0.0;
    int n = 0;
    for (;;) {
      const auto blk = run.classical_run();
      if (blk.empty()) {
        hal::InputEvent ev{};
        if (!run.next(ev)) break;
        if (ev.kind == hal::InputEvent::Kind::Classical) {
          const double e = run.last_classical().accel - run.last_classical().a_sensed;
          s1 += e;
          s2 += e * e;
          ++n;
        }
        continue;
      }
      for (const sim::ClassicalTruth& ct : blk) {
        const double e = ct.accel - ct.a_sensed;
        s1 += e;
        s2 += e * e;
        ++n;
      }
      run.consume_classical(blk.size());
    }
    REQUIRE(n == kN);
    const double var = (s2 - s1 * s1 / n) / (n - 1);
    INFO("rate " << rate << " Hz: density " << var / rate << " against " << density);
    CHECK(std::abs(var / rate / density - 1.0) < 5.0 * std::sqrt(2.0 / (n - 1)));
  }
}

TEST_CASE("classical rate: the engine configuration follows the rate and the filter", "[sim][classical][rate]") {
  sim::ScenarioConfig sc{};
  set_classical_rate(sc.classical, 4000.0);
  sc.classical.anti_alias = sim::AntiAliasConfig{sim::AntiAliasKind::Butterworth, 2, 0.25};
  core::EngineConfig base{};
  base.classical.max_gap_s = 1e-3;  // 4 periods at 4 kHz, less than 2 at 100 Hz
  const core::EngineConfig ec = sim::engine_config(sc, base);
  CHECK(ec.classical.rate_hz == 4000.0);
  CHECK(ec.classical.white_sigma == Approx(1.4e-3 * std::sqrt(20.0)).epsilon(1e-15));
  // 2nd order at 1 kHz: sqrt(2) / (2 pi 1000).
  CHECK(ec.classical.group_delay_s == Approx(std::sqrt(2.0) / (2.0 * kPi * 1000.0)).epsilon(1e-12));
  CHECK(ec.classical.max_gap_s == 1e-3);
  CHECK(core::validate(ec).ok);
  // At 100 Hz a 1 ms gap limit is shorter than a period: raised to two.
  set_classical_rate(sc.classical, 100.0);
  const core::EngineConfig slow = sim::engine_config(sc, base);
  CHECK(slow.classical.max_gap_s == 2.0 / 100.0);
  CHECK(slow.classical.group_delay_s == Approx(std::sqrt(2.0) / (2.0 * kPi * 25.0)).epsilon(1e-12));
  CHECK(core::validate(slow).ok);
  // The ideal sampler: no delay.
  CHECK(sim::engine_config(sim::ScenarioConfig{}).classical.group_delay_s == 0.0);
}

TEST_CASE("classical rate: a study at another rate, and the rates refused", "[sim][classical][rate]") {
  sim::StudyConfig st = sim::make_study("figs6-8", 1, 2, 10.0);
  sim::set_classical_rate(st, 1000.0);
  for (const sim::CaseConfig& c : st.cases) {
    CHECK(c.scenario.classical.rate_hz == 1000.0);
    CHECK(c.scenario.classical.white_sigma == Approx(1.4e-3 * std::sqrt(5.0)).epsilon(1e-15));
    CHECK(c.engine.classical.rate_hz == 1000.0);
    CHECK(c.engine.classical.white_sigma == c.scenario.classical.white_sigma);
  }
  CHECK(st.cases[0].engine.mode == core::Mode::Paper);  // the method is kept
  CHECK(st.cases[1].engine.mode == core::Mode::QFusion);
  for (double bad : {99.9, 4000.1, 0.0, -200.0, std::nan("")}) {
    sim::StudyConfig s = sim::make_study("figs6-8", 1, 2, 10.0);
    CHECK_THROWS_AS(sim::set_classical_rate(s, bad), std::invalid_argument);
  }
  // The jitter study's +-1 ms is more than half a period at 4 kHz.
  sim::StudyConfig jit = sim::make_study("jitter", 1, 2, 10.0);
  CHECK_THROWS_WITH(sim::set_classical_rate(jit, 4000.0), Catch::Contains("timestamp_jitter_s"));
}

TEST_CASE("classical rate: the vibration study's 1 kHz and 4 kHz cases share the 200 Hz case's truth", "[sim][classical][rate]") {
  const sim::StudyConfig st = sim::make_study("vibration", 3, 2, 10.0);
  const sim::CaseConfig* q200 = nullptr;
  const sim::CaseConfig* fast[2] = {nullptr, nullptr};
  for (const sim::CaseConfig& c : st.cases) {
    if (c.name == "qfusion") q200 = &c;
    if (c.name == "qfusion-1khz") fast[0] = &c;
    if (c.name == "qfusion-4khz") fast[1] = &c;
  }
  REQUIRE(q200 != nullptr);
  REQUIRE(fast[0] != nullptr);
  REQUIRE(fast[1] != nullptr);
  const double rates[2] = {1000.0, 4000.0};
  for (int i = 0; i < 2; ++i) {
    const sim::CaseConfig& c = *fast[i];
    CHECK(c.scenario.classical.rate_hz == rates[i]);
    CHECK(c.engine.classical.rate_hz == rates[i]);
    CHECK(c.scenario.classical.anti_alias.kind == sim::AntiAliasKind::Butterworth);
    CHECK(c.engine.classical.group_delay_s > 0.0);
    CHECK(c.engine.mode == core::Mode::QFusion);
    CHECK(c.scenario.seed == q200->scenario.seed);
    CHECK(c.profile == sim::ProfileKind::Vibration);
    // The same truth run by run: the same tones, the same slow process
    // (its start state: the same stream and seed).
    for (std::uint64_t run = 0; run < 3; ++run) {
      const auto a = sim::make_scenario(*q200, run);
      const auto b = sim::make_scenario(c, run);
      const auto& ta = dynamic_cast<const sim::VibrationTruth&>(a->truth()).tones();
      const auto& tb = dynamic_cast<const sim::VibrationTruth&>(b->truth()).tones();
      REQUIRE(ta.size() == 3);
      REQUIRE(ta.size() == tb.size());
      for (std::size_t k = 0; k < ta.size(); ++k) {
        CHECK(ta[k].frequency_hz == tb[k].frequency_hz);
        CHECK(ta[k].amplitude == tb[k].amplitude);
        CHECK(ta[k].phase_rad == tb[k].phase_rad);
      }
      CHECK(a->truth().state().a == b->truth().state().a);
      CHECK(a->truth().state().jerk == b->truth().state().jerk);
    }
  }
}
