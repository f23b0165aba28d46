// Resuming from a checkpoint after an outage, on a new time base
// (Engine::resume, docs/checkpoints.md).
#include <catch2/catch.hpp>

#include <cmath>

#include "checkpoint_helpers.hpp"
#include "qfusion/core/filter_state.hpp"

using namespace qfusion::core;
using namespace qfusion::testsupport;
namespace hal = qfusion::hal;

TEST_CASE("resume after an outage: estimates kept, covariance propagated by the filter model", "[checkpoint]") {
  const EngineSnapshot s = real_snapshot();
  const EngineConfig cfg = sf_config();
  const double outage = 600.0;
  RecordingSink sink;
  Engine e(cfg, sink);
  REQUIRE(e.resume(s, outage));
  using state::flat;
  using state::kConstBias;
  using state::kGmBias;
  using state::kScale;
  CHECK(e.filter().bias() == s.x[kConstBias] + s.x[kGmBias] * std::exp(-outage / cfg.filter.gm_tau_s));
  CHECK(e.filter().scale_factor() == s.x[kScale]);
  // Gauss-Markov: var(t) = P11 e^{-2t/tau} + sigma^2 (1 - e^{-2t/tau}); the
  // random constant and the scale factor keep their variance.
  const double ee = std::exp(-2.0 * outage / cfg.filter.gm_tau_s);
  const double q = cfg.filter.gm_sigma * cfg.filter.gm_sigma;
  const BiasFilter::Mat& P = e.filter().covariance();
  CHECK(P(kGmBias, kGmBias) == Approx(s.P[flat(kGmBias, kGmBias)] * ee + q * (1.0 - ee)).epsilon(1e-12));
  CHECK(P(kConstBias, kConstBias) == s.P[flat(kConstBias, kConstBias)]);
  CHECK(P(kScale, kScale) == s.P[flat(kScale, kScale)]);
  CHECK(P(kGmBias, kGmBias) > s.P[flat(kGmBias, kGmBias)]);  // the outage inflated it
  const double b_resumed = e.filter().bias();

  // The fringe estimate: kept, its covariance F P F^T + Q over the outage
  // (the tracker's model, fringe_tracker.hpp: F = [I, t I; 0, I], the
  // levels' random walk q_l t plus the integrated rate walk q_r t^3 / 3,
  // q_r t^2 / 2 across, q_r t on the rates), the resolver given the wider
  // one; the tracker's time base and the stamp-jitter estimators restart.
  EngineSnapshot r;
  e.snapshot(r);
  const FringeSnapshot &f0 = s.fringe[0], &f1 = r.fringe[0];
  REQUIRE(f0.started == 1);
  double F[4][4] = {{1, 0, outage, 0}, {0, 1, 0, outage}, {0, 0, 1, 0}, {0, 0, 0, 1}};
  const double ql = cfg.fringe.drift_sigma * cfg.fringe.drift_sigma;
  const double qr = cfg.fringe.rate_drift_sigma * cfg.fringe.rate_drift_sigma;
  double Q[4][4] = {};
  for (int i = 0; i < 2; ++i) {
    Q[i][i] = ql * outage + qr * outage * outage * outage / 3.0;
    Q[i][i + 2] = Q[i + 2][i] = qr * outage * outage / 2.0;
    Q[i + 2][i + 2] = qr * outage;
  }
  for (int i = 0; i < 4; ++i) {
    CHECK(f1.x[i] == f0.x[i]);
    for (int j = 0; j < 4; ++j) {
      double want = Q[i][j];
      for (int k = 0; k < 4; ++k) {
        for (int l = 0; l < 4; ++l) want += F[i][k] * f0.P[k * 4 + l] * F[j][l];
      }
      CHECK(f1.P[i * 4 + j] == Approx(want).epsilon(1e-12).margin(1e-18));
    }
  }
  CHECK(f1.P[5] > f0.P[5]);  // the outage widened the contrast's variance
  CHECK(f1.started == 0);
  CHECK(f1.offset == f0.x[0]);
  CHECK(f1.contrast == f0.x[1]);
  CHECK(f1.var_offset == f1.P[0]);
  CHECK(f1.var_contrast == f1.P[5]);
  CHECK(f1.cov == f1.P[1]);
  CHECK(r.classical_jitter.n == 0);
  CHECK(r.trigger_jitter.n == 0);

  // The next run: new time base (here 1000 s later on the monotonic clock),
  // the first output carries the restored bias and the last fringe, and says
  // that quantum aiding is missing until a shot is accepted.
  GenConfig g = clean_gen(30.0, 12);
  g.t_start_ns = 1000'000'000'000;
  g.scale_factor = 3e-4;
  const Generated gen = generate(g);
  for (const hal::InputEvent& ev : gen.events) e.on_event(ev);
  REQUIRE(!sink.fused.empty());
  CHECK(sink.fused.front().bias == b_resumed);
  CHECK(sink.fused.front().fringe == s.last_fringe);
  CHECK((sink.fused.front().flags & hal::fused_flags::kNoQuantumAiding) != 0);
  // The first shot after the restart is accepted with the restored bias.
  REQUIRE(!sink.shots.empty());
  CHECK(sink.shots.front().decision == hal::ShotDecision::Accepted);
  CHECK((sink.fused.back().flags & hal::fused_flags::kNoQuantumAiding) == 0);
}

TEST_CASE("a resumed engine starts converged while a fresh one has to relearn", "[checkpoint]") {
  // Without scale-factor estimation (with it, b and s are told apart only
  // slowly at a near-constant a). The snapshot's bias sigma after 60 shots
  // is about sqrt(sigma_q^2 + sigma_c^2) / sqrt(60) = 1.5e-3 / 7.7 = 2e-4;
  // a fresh filter starts at the 1e-2 prior and after the 3 shots of 3 s is
  // near 1.5e-3 / sqrt(3) = 8.7e-4: the resumed one is over 3 times better.
  EngineConfig cfg;
  cfg.filter.estimate_scale_factor = false;
  const EngineSnapshot s = real_snapshot(cfg);
  const Generated gen = generate(clean_gen(3.0, 13));
  RecordingSink rs, fs;
  Engine resumed(cfg, rs), fresh(cfg, fs);
  REQUIRE(resumed.resume(s, 5.0));
  for (const hal::InputEvent& ev : gen.events) {
    resumed.on_event(ev);
    fresh.on_event(ev);
  }
  REQUIRE(!rs.shots.empty());
  REQUIRE(!fs.shots.empty());
  const double sr = std::sqrt(resumed.filter().bias_variance());
  const double sf = std::sqrt(fresh.filter().bias_variance());
  INFO("resumed sigma " << sr << ", fresh " << sf);
  CHECK(sr * 3.0 < sf);
  CHECK(rs.shots.front().decision == hal::ShotDecision::Accepted);
}

// The ring must stay in time order (ClassicalRing::last_at_or_before bisects
// it): restoring an engine that has run past the snapshot drops its newer
// samples, and it then continues exactly like a fresh engine restored from
// the same snapshot. Kept, they would sit before the restored stream's samples
// in the ring and the bisection would find windows in the wrong place.
TEST_CASE("an engine restored after running past the snapshot continues like a fresh one", "[checkpoint]") {
  GenConfig g = clean_gen(200.0, 37);
  g.amp = 0.3;
  const std::vector<hal::InputEvent> events = jittered(generate(g).events, 20.0, 20.0);
  EngineConfig cfg = sf_config();
  cfg.filter.output_bias_tau_s = 0.0;
  const hal::TimeNs t_cut = g.t_start_ns + static_cast<hal::TimeNs>(100.8 * 1e9);
  std::size_t k = 0;
  while (k < events.size() && event_time(events[k]) < t_cut) ++k;
  RecordingSink first;
  Engine b(cfg, first);
  for (std::size_t i = 0; i < k; ++i) b.on_event(events[i]);
  EngineSnapshot snap;
  b.snapshot(snap);
  REQUIRE(snap.pending_shots == 0u);
  for (std::size_t i = k; i < events.size(); ++i) b.on_event(events[i]);  // runs on to 200 s

  RecordingSink fresh_sink;
  Engine fresh(cfg, fresh_sink);
  REQUIRE(fresh.restore(snap));
  REQUIRE(b.restore(snap));
  RecordingSink& used_sink = first;  // b's sink, from here on
  used_sink.shots.clear();
  used_sink.fused.clear();
  for (std::size_t i = k; i < k + (events.size() - k) / 2; ++i) {
    fresh.on_event(events[i]);
    b.on_event(events[i]);
  }
  REQUIRE(fresh_sink.shots.size() > 40);
  CHECK(fresh.counters().shot_count(hal::ShotDecision::Accepted) > 40u);
  CHECK(mismatches(fresh_sink.shots, 0, used_sink.shots) == 0u);
  CHECK(mismatches(fresh_sink.fused, 0, used_sink.fused) == 0u);
}
