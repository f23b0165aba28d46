// Engine estimation: bias convergence against a sigma derived from the
// filter's model, paper mode (eq 3.5), the missing-aiding flag, and restoring
// a checkpointed filter state.
#include <catch2/catch.hpp>

#include <Eigen/Core>
#include <cmath>
#include <vector>

#include "engine_helpers.hpp"
#include "engine_run.hpp"

using namespace qfusion::core;
using namespace qfusion::testsupport;
namespace hal = qfusion::hal;
using hal::ShotDecision;

namespace {

// Expected posterior sigma of the total bias after k shots, from the filter's
// own model (docs/method.md): states [b_c, b_gm], P0 = diag(s0^2, gm^2),
// Phi = diag(1, e^{-dt/tau}), Qd = diag(0, gm^2 (1 - e^{-2dt/tau})), H = [1, 1],
// R = sigma_q^2 + sigma_c^2 sum w^2 + sigma_pred^2. With the trigger 1.5 ms
// after a sample, the 2 ms window is centred in a 5 ms interval: w = (0.5, 0.5),
// sum w^2 = 0.5. The covariance recursion does not depend on the data.
std::vector<double> expected_bias_sigma(const EngineConfig& cfg, double sigma_q, std::size_t shots) {
  const double wss = 0.5;
  const double R = sigma_q * sigma_q + cfg.classical.white_sigma * cfg.classical.white_sigma * wss +
                   cfg.classical.prediction_sigma * cfg.classical.prediction_sigma;
  Eigen::Matrix2d P = Eigen::Matrix2d::Zero();
  // The test's own two-state model [b_c, b_gm] (no scale factor): indexed
  // 0, 1 on purpose, independent of the filter's state::Index.
  P(0, 0) = cfg.filter.const_bias_sigma0 * cfg.filter.const_bias_sigma0;
  P(1, 1) = cfg.filter.gm_sigma * cfg.filter.gm_sigma;
  const double e = std::exp(-1.0 / cfg.filter.gm_tau_s);
  const Eigen::RowVector2d H(1.0, 1.0);
  std::vector<double> out;
  bool first = true;
  for (std::size_t k = 0; k < shots; ++k) {
    if (!first) {
      Eigen::Matrix2d F = Eigen::Matrix2d::Identity();
      F(1, 1) = e;
      P = F * P * F.transpose();
      P(1, 1) += cfg.filter.gm_sigma * cfg.filter.gm_sigma * (1.0 - e * e);
    }
    first = false;
    const double S = (H * P * H.transpose())(0, 0) + R;
    const Eigen::Vector2d K = P * H.transpose() / S;
    P = (Eigen::Matrix2d::Identity() - K * H) * P;
    out.push_back(std::sqrt((H * P * H.transpose())(0, 0)));
  }
  return out;
}

}  // namespace

TEST_CASE("engine bias converges to the injected bias within the derived sigma", "[engine][statistical]") {
  const GenConfig g = clean_gen(300.0, 111);
  const Generated gen = generate(g);
  // R is derived for the interpolating prediction (sum w^2 = 0.5); the
  // smoother's variance has its own tests (test_window_smoother.cpp).
  EngineConfig cfg = known_model_config();
  cfg.classical.window_smoother = false;
  Run run{cfg};
  run.feed(gen.events);
  run.eng.flush();
  REQUIRE(run.sink.shots.size() == gen.shots.size());
  const std::vector<double> sig = expected_bias_sigma(cfg, g.quantum_accel_sigma, gen.shots.size());
  for (std::size_t k : {std::size_t{10}, std::size_t{100}, std::size_t{200}, gen.shots.size() - 1}) {
    const hal::ShotStatus& s = run.sink.shots[k];
    const ShotTruth& st = gen.shots[k];
    INFO("shot " << k << ": bias " << s.bias << " truth " << st.bias << ", sigma " << s.bias_sigma
                 << " (derived " << sig[k] << ")");
    REQUIRE(s.decision == ShotDecision::Accepted);
    // the filter's sigma is the model's (honest R): within 10 %
    CHECK(s.bias_sigma == Approx(sig[k]).epsilon(0.10));
    // the estimate is within 4 derived sigma of the truth
    CHECK(std::fabs(s.bias - st.bias) <= 4.0 * sig[k]);
  }
  // converged well below the initial 1e-2
  CHECK(sig.back() < 3e-4);

  // Output: a_out = (a_c - b)/(1 + s) for every sample, and its sigma honest:
  // over the last 100 s, mean of ((a_out - a)/sigma)^2 is ~1. The white
  // classical noise dominates (sigma_c 1.4e-3 vs bias sigma ~1e-4), so the
  // mean of 20000 near-independent chi2(1) values has sd ~ sqrt(2/20000) = 0.01;
  // the shared bias error adds < 1 %. Accept [0.9, 1.1].
  REQUIRE(run.sink.fused.size() == gen.sample_t.size());
  double sum = 0.0;
  std::size_t n = 0;
  std::size_t ci = 0;
  for (std::size_t i = 0; i < run.sink.fused.size(); ++i) {
    const hal::FusedOutput& o = run.sink.fused[i];
    while (gen.events[ci].kind != hal::InputEvent::Kind::Classical) ++ci;
    const hal::ClassicalSample& cs = gen.events[ci++].classical;
    REQUIRE(o.t == cs.t);
    REQUIRE(o.seq == cs.seq);
    REQUIRE(o.accel == Approx((cs.accel - o.bias) / (1.0 + o.scale_factor)).epsilon(1e-13).margin(1e-12));
    if (o.t >= g.t_start_ns + 200 * kNsPerS) {
      const double e = (o.accel - gen.sample_truth[i]) / o.accel_sigma;
      sum += e * e;
      ++n;
    }
  }
  const double m = sum / static_cast<double>(n);
  INFO("mean normalised squared output error " << m << " over " << n);
  CHECK(m > 0.9);
  CHECK(m < 1.1);
}

TEST_CASE("engine in paper mode: nearest raw sample, nothing rejected, a_out = a_c - b", "[engine]") {
  const GenConfig g = clean_gen(120.0, 112);
  const Generated gen = generate(g);
  const EngineConfig cfg = paper_config();
  REQUIRE(validate(cfg).ok);
  Run run{cfg};
  run.feed(gen.events);
  run.eng.flush();
  REQUIRE(run.sink.shots.size() == gen.shots.size());
  for (const hal::ShotStatus& s : run.sink.shots) REQUIRE(s.decision == ShotDecision::Accepted);
  const hal::ShotStatus& last = run.sink.shots.back();
  INFO("paper mode bias " << last.bias << " truth " << gen.shots.back().bias << " sigma " << last.bias_sigma);
  CHECK(std::fabs(last.bias - gen.shots.back().bias) <= 4.0 * last.bias_sigma);
  CHECK(last.bias_sigma < 5e-4);
  std::size_t ci = 0;
  for (const hal::FusedOutput& o : run.sink.fused) {
    while (gen.events[ci].kind != hal::InputEvent::Kind::Classical) ++ci;
    const hal::ClassicalSample& cs = gen.events[ci++].classical;
    REQUIRE(o.accel == Approx(cs.accel - o.bias).epsilon(1e-13).margin(1e-12));  // eq 3.5
  }
}

TEST_CASE("engine flags missing quantum aiding", "[engine]") {
  // No readouts between 5 s and 20 s: after aiding_timeout_s (10 s) without an
  // accepted shot the outputs say so; the flag clears after the next accepted shot.
  const GenConfig g = clean_gen(30.0, 116);
  const Generated gen = generate(g);
  std::vector<hal::InputEvent> ev;
  for (const hal::InputEvent& e : gen.events) {
    if (e.kind == hal::InputEvent::Kind::Readout && e.readout.t_rx > g.t_start_ns + 5 * kNsPerS &&
        e.readout.t_rx < g.t_start_ns + 20 * kNsPerS)
      continue;
    ev.push_back(e);
  }
  Run run{known_model_config()};
  run.feed(ev);
  run.eng.flush();
  hal::TimeNs last_ok = 0;
  for (const ShotTruth& st : gen.shots)
    if (st.t < g.t_start_ns + 5 * kNsPerS) last_ok = st.t;
  for (const hal::FusedOutput& o : run.sink.fused) {
    const bool flagged = (o.flags & hal::fused_flags::kNoQuantumAiding) != 0;
    if (o.t > g.t_start_ns + 3 * kNsPerS && o.t < last_ok + 9 * kNsPerS) REQUIRE_FALSE(flagged);
    if (o.t > last_ok + 11 * kNsPerS && o.t < g.t_start_ns + 20 * kNsPerS) REQUIRE(flagged);
    if (o.t > g.t_start_ns + 22 * kNsPerS) REQUIRE_FALSE(flagged);
  }
}

TEST_CASE("engine restores a checkpointed filter state", "[engine]") {
  Run run{known_model_config()};
  BiasFilter::Vec x(1e-3, 2e-4, 0.0);
  BiasFilter::Mat P = BiasFilter::Mat::Zero();
  P(state::kConstBias, state::kConstBias) = 1e-8;
  P(state::kGmBias, state::kGmBias) = 4e-9;
  run.eng.restore_filter(x, P);
  CHECK(run.eng.filter().state() == x);
  CHECK(run.eng.filter().covariance() == P);
  CHECK(run.eng.filter().bias() == Approx(1.2e-3).epsilon(1e-15));
}
