// The engine on the simulated paper scenario (1000 s, paper defaults):
// fused navigation against classical-only navigation, and fringe decisions
// against the truth.
//
// Expected velocity errors (b0 = 1e-3 constant bias, sigma_gm = 1e-3 with
// tau = 2000 s, sigma_c = 1.4e-3 per 200 Hz sample, t = 1000 s):
//
// Classical-only: e_c(t) = int (b + w) = b t + (GM drift) + random walk of w.
//   b = b0 + b_gm(0), b_gm(0) ~ N(0, sigma_gm^2), so E[e_c(t)^2] ~=
//   (b0^2 + sigma_gm^2) t^2 (+ sigma_c^2 dt t = (3.1e-3 m/s)^2, negligible).
//   The metric here is the RMS over (0, t] of the error, whose mean square for
//   a linearly growing error is 1/3 of the end value's:
//   E[rms_c^2] = (b0^2 + sigma_gm^2) t^2 / 3 = (0.816 m/s)^2.
//
// Fused: e_f(t) = int w + int (b - b_hat). The filter's b_hat is (close to)
//   the running mean of the shot residuals z_k = b + eps_k at 1 Hz, so
//   int_0^t (b - b_hat) = -sum_k eps_k ln(t / k) and E[e_f(t)^2] = 2 sigma_z^2
//   t dt_shot, E[rms_f^2] = sigma_z^2 t dt_shot.
//   qfusion: sigma_z^2 = sigma_q^2 + sigma_c^2 sum w^2 (window prediction,
//   sum w^2 ~ 0.5) = (6.2e-4)^2 + (1.4e-3)^2 / 2 -> sigma_z = 1.17e-3,
//   rms_f ~ 0.037 m/s, so the expected ratio is ~22 (measured over 16 seeds:
//   0.030 m/s, ratio 21).
//   paper: the prior is the raw nearest sample (sigma_c, no sqrt(1/2)), a
//   2.3 ms offset from the window centre (jerk * 2.3 ms = 1.4e-3 rms), and
//   near-peak branch flips are accepted: sigma_z,eff ~ 1.6e-3, ratio ~12-16
//   (measured: 12).
//
// So the ratio is ~20x for qfusion and ~12x for the paper's method, not
// ~100x: the fused velocity error is the integrated shot-measurement noise,
// which grows as sqrt(t) while the classical one grows as t. Per seed the
// ratio is NOT bounded: b = b0 + b_gm(0) is near zero for ~4 % of seeds
// (|b| < 9e-5), where classical-only navigation is accidentally good. The
// test therefore bounds the ensemble ratio sqrt(mean rms_c^2 / mean rms_f^2)
// over K = 12 fixed seeds:
//   mean(b^2)/1e-6 ~ noncentral chi-square(12 dof, lambda 12)/12: mean 2,
//   sd 0.71, 5 % quantile ~1.0; mean(rms_f^2) over 12 runs (~2 dof each) has
//   a 95 % quantile ~1.5 E. At both 5 % corners at once the qfusion ratio is
//   sqrt((1e-6 t^2/3) / (1.5 * 1.37e-6 t)) = 12.7, so ratio >= 10 fails with
//   probability well below 1 % for a random choice of seeds; for the paper's
//   method the same corners give ~9, so its bound is 5.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

#include "qfusion/core/config.hpp"
#include "qfusion/sim/run.hpp"
#include "qfusion/sim/scenario.hpp"

using namespace qfusion;

namespace {

constexpr int kSeeds = 12;

struct Ensemble {
  double ms_classical = 0.0;  // mean over seeds of rms_c(1000 s)^2
  double ms_fused = 0.0;
  std::uint64_t accepted = 0;
  std::uint64_t shots = 0;
  std::uint64_t wrong = 0;
  std::uint64_t slips = 0;
  bool all_ok = true;
};

Ensemble run_ensemble(core::Mode mode) {
  Ensemble e{};
  for (int k = 0; k < kSeeds; ++k) {
    sim::ScenarioConfig sc{};
    sc.seed = static_cast<std::uint64_t>(100 + k);
    const core::EngineConfig base = mode == core::Mode::Paper ? core::paper_config() : core::EngineConfig{};
    const sim::RunResult r = sim::run_scenario(sc, sim::engine_config(sc, base));
    e.all_ok = e.all_ok && r.engine_configured && r.fused_unmatched == 0 && r.fringe.no_truth == 0 &&
               r.fused_outputs == 200001 && r.counters.readouts_matched == 1000 &&
               r.fringe.decisions[static_cast<int>(hal::ShotDecision::MissingReadout)] == 0;
    const sim::CheckpointErrors& cp = r.checkpoints.back();
    REQUIRE(cp.t_s == 1000.0);
    REQUIRE(cp.reached);
    const double c = cp.classical[sim::kVelocity].rms, f = cp.fused[sim::kVelocity].rms;
    UNSCOPED_INFO("seed " << sc.seed << ": v rms classical " << c << " fused " << f << " wrong "
                          << r.fringe.wrong << " accepted " << r.fringe.accepted);
    e.ms_classical += c * c / kSeeds;
    e.ms_fused += f * f / kSeeds;
    e.accepted += r.fringe.accepted;
    e.shots += r.fringe.shots;
    e.wrong += r.fringe.wrong;
    e.slips += r.fringe.slips;
  }
  return e;
}

}  // namespace

TEST_CASE("qfusion mode: fused velocity error 10x below classical-only, no wrong fringe accepted",
          "[sim][e2e]") {
  const Ensemble e = run_ensemble(core::Mode::QFusion);
  const double ratio = std::sqrt(e.ms_classical / e.ms_fused);
  INFO("ensemble v rms classical " << std::sqrt(e.ms_classical) << " fused " << std::sqrt(e.ms_fused)
                                   << " ratio " << ratio);
  CHECK(e.all_ok);
  CHECK(ratio >= 10.0);
  // The validation gate (P(wrong) <= 1e-6 per shot) makes a wrong accepted
  // fringe in 12000 shots a < 1 % event even if every shot were marginal.
  CHECK(e.wrong == 0);
  CHECK(e.slips == 0);
  // Rejections are mostly low-slope shots (|cos phi| < 0.05: 3.2 % of
  // uniformly spread phases) plus a few ambiguous ones.
  CHECK(e.shots == 12000u);
  CHECK(static_cast<double>(e.accepted) >= 0.9 * static_cast<double>(e.shots));
}

TEST_CASE("paper mode: fused velocity error well below classical-only", "[sim][e2e]") {
  const Ensemble e = run_ensemble(core::Mode::Paper);
  const double ratio = std::sqrt(e.ms_classical / e.ms_fused);
  INFO("ensemble v rms classical " << std::sqrt(e.ms_classical) << " fused " << std::sqrt(e.ms_fused)
                                   << " ratio " << ratio << " wrong (near-peak branch flips) " << e.wrong);
  CHECK(e.all_ok);
  CHECK(ratio >= 5.0);
  CHECK(e.accepted == e.shots);  // the paper's method rejects nothing
  // Its wrong choices are branch flips at the fringe peaks, where the two
  // branches' candidates nearly coincide; never a whole-fringe slip.
  CHECK(e.slips == 0);
}

TEST_CASE("qfusion mode, other sensor set-ups: no wrong fringe accepted", "[sim][e2e]") {
  struct Case {
    core::QuantumNoise noise;
    int channels;
    core::DualCombine dual;
  };
  const Case cases[] = {
      {core::QuantumNoise::Projection, 1, core::DualCombine::Weighted},
      {core::QuantumNoise::Detection, 1, core::DualCombine::Weighted},
      {core::QuantumNoise::Acceleration, 2, core::DualCombine::Weighted},
      {core::QuantumNoise::Projection, 2, core::DualCombine::Switch},
      {core::QuantumNoise::Detection, 2, core::DualCombine::Weighted},
  };
  for (const Case& c : cases) {
    sim::ScenarioConfig sc{};
    sc.seed = 7;
    sc.duration_s = 200.0;
    sc.atom.noise.model = c.noise;
    sc.atom.atom.channels = c.channels;
    core::EngineConfig base{};
    base.dual = c.dual;
    const sim::RunResult r = sim::run_scenario(sc, sim::engine_config(sc, base));
    INFO("noise " << static_cast<int>(c.noise) << " channels " << c.channels << " dual "
                  << static_cast<int>(c.dual) << " accepted " << r.fringe.accepted);
    CHECK(r.engine_configured);
    CHECK(r.fringe.shots == 200u);
    CHECK(r.fringe.no_truth == 0u);
    CHECK(r.fringe.wrong == 0u);
    CHECK(r.fringe.accepted >= 150u);
    const sim::CheckpointErrors& cp = r.checkpoints.back();
    // Per seed the classical error is not bounded below (b0 + b_gm(0) can be
    // near zero, see the header), so the fused RMS over (0, 200 s] is checked
    // against the larger of the classical one and 0.1 m/s, 5x the expected
    // fused sigma_z sqrt(t) ~ 1.5e-3 * sqrt(200) = 0.02 m/s.
    CHECK(cp.fused[sim::kVelocity].rms < std::max(cp.classical[sim::kVelocity].rms, 0.1));
  }
}
