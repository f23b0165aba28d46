// The smoother over the real engine: its forward pass is the engine's bias
// filter again, and its smoothed sigmas agree with the Monte Carlo errors.
#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "qfusion/sim/montecarlo.hpp"
#include "qfusion/sim/run.hpp"
#include "qfusion/smoother/rts_smoother.hpp"
#include "qfusion/smoother/session_recorder.hpp"

using namespace qfusion;

namespace {

// The engine's applied updates, and everything on to the recorder.
class Tee final : public core::FilterObserver {
 public:
  explicit Tee(smoother::SessionRecorder& rec) : rec_(rec) {}
  void on_filter_step(const core::FilterStep& s) override {
    if (s.kind == core::FilterStep::Kind::Update && s.applied) steps.push_back(s);
    rec_.on_filter_step(s);
  }
  std::vector<core::FilterStep> steps;

 private:
  smoother::SessionRecorder& rec_;
};

class Feed final : public sim::RunObserver {
 public:
  explicit Feed(smoother::SessionRecorder& rec) : rec_(rec) {}
  void on_sample(const sim::SampleRecord& r) override { rec_.on_fused(*r.fused); }

 private:
  smoother::SessionRecorder& rec_;
};

struct Node {
  std::int64_t t;
  smoother::Vec5 x;
  smoother::Mat5 P;
};
class Nodes final : public smoother::SmoothedSink {
 public:
  void on_smoothed(const smoother::SmoothedSample&) override { ++samples; }
  void on_forward_node(std::int64_t t, const smoother::Vec5& x, const smoother::Mat5& P) override {
    nodes.push_back({t, x, P});
  }
  std::vector<Node> nodes;
  std::uint64_t samples = 0;
};

}  // namespace

TEST_CASE("smoother: its forward pass reproduces the engine's bias filter at every accepted shot", "[smoother]") {
  sim::ScenarioConfig sc{};
  sc.duration_s = 120.0;
  sc.classical.scale_factor = 150e-6;  // the scale-factor state has something to find
  const core::EngineConfig ec = sim::engine_config(sc, core::EngineConfig{});
  REQUIRE(ec.filter.estimate_scale_factor);
  smoother::SessionRecorder rec;
  std::string err;
  REQUIRE(rec.open(err));
  Tee tee(rec);
  Feed feed(rec);
  sim::RunOptions ro;
  ro.observer = &feed;
  ro.filter_observer = &tee;
  const sim::RunResult r = sim::run_scenario(sc, ec, ro);
  REQUIRE(r.engine_configured);
  Nodes nodes;
  const smoother::SmoothResult res = smoother::smooth_session(rec, smoother::smoother_config(ec), nodes);
  REQUIRE(res.ok);
  REQUIRE(tee.steps.size() > 100);
  REQUIRE(nodes.nodes.size() == tee.steps.size());
  CHECK(nodes.samples == r.fused_outputs);
  // Rounding: the engine predicts once per shot, the smoother over every
  // 5 ms sample (the Gauss-Markov factor and variance compose exactly in
  // exact arithmetic), and a_c is rebuilt from the fused output as
  // accel (1 + s) + b: relative differences of some 1e-15 per step, over
  // ~120 updates that each pull the state by a fraction of its sigma.
  // 1e-9 of each state's own sigma (and of sqrt(P_ii P_jj)) is far above
  // that and far below any modelling difference (a shot variance r off by
  // 0.1 % shows at 1e-3 sigma in the states, 8e-7 in the covariance).
  double worst_x = 0.0, worst_P = 0.0;
  for (std::size_t k = 0; k < tee.steps.size(); ++k) {
    const core::FilterStep& e = tee.steps[k];
    const Node& n = nodes.nodes[k];
    REQUIRE(n.t == e.t_ns);
    for (int i = 0; i < 3; ++i) {
      const double sd = std::sqrt(e.P_after(i, i));
      if (sd > 0.0) worst_x = std::max(worst_x, std::fabs(n.x(i) - e.x_after(i)) / sd);
      for (int j = 0; j < 3; ++j) {
        const double norm = std::sqrt(e.P_after(i, i) * e.P_after(j, j));
        if (norm > 0.0) worst_P = std::max(worst_P, std::fabs(n.P(i, j) - e.P_after(i, j)) / norm);
      }
    }
  }
  INFO("worst state difference / sigma " << worst_x << ", covariance " << worst_P);
  CHECK(worst_x < 1e-9);
  CHECK(worst_P < 1e-9);
}

TEST_CASE("smoother: the smoothed sigmas match the Monte Carlo errors (chi-square bounds)", "[smoother][consistency]") {
  // figs6-8's qfusion case (scale-factor state on), 50 runs x 300 s, with
  // the truth drawn from the filter's own priors as in test_consistency.cpp
  // (b_c ~ N(0, sigma_b0^2); the fringe as configured) so that the model
  // claims consistency. Statistic at checkpoint t, per quantity q (smoothed
  // velocity, position, bias):
  //   rho = rms over runs of the smoother's sigma / rms of its error.
  // Consistent means e_r = s_r z_r with z_r iid N(0, 1) (independent runs);
  // with equal s_r, rho = sqrt(N / chi^2(N)), and its two-sided 99.9 %
  // interval for N = 50 is [sqrt(50 / chi^2_0.9995(50)), sqrt(50 /
  // chi^2_0.0005(50))] = [0.7472, 1.4599] (Wilson-Hilferty quantiles, as in
  // test_consistency.cpp). The smoothed sigmas differ little between runs
  // (the same shots accepted, the same model), so N_eff ~ N. A sigma 50 %
  // too small or too large leaves the interval.
  constexpr std::uint64_t kRuns = 50;
  sim::StudyConfig st = sim::make_study("figs6-8", 7, kRuns, 300.0);
  sim::CaseConfig c = st.cases[1];
  REQUIRE(c.engine.mode == core::Mode::QFusion);
  const double sigma_b0 = core::FilterConfig{}.const_bias_sigma0;
  c.scenario.classical.draw_const_bias = true;
  c.scenario.classical.const_bias_sigma = sigma_b0;
  core::EngineConfig base{};
  base.fringe.estimate = false;
  c.engine = sim::engine_config(c.scenario, base);
  c.engine.filter.const_bias_sigma0 = sigma_b0;
  REQUIRE(c.engine.filter.estimate_scale_factor);

  sim::CampaignOptions opt;
  opt.runs = kRuns;
  opt.threads = 2;
  opt.bin_s = 1.0;
  opt.predict = false;
  opt.smooth = true;
  const sim::CampaignResult r = sim::run_campaign(c, opt);
  REQUIRE(r.engine_refused == 0);
  REQUIRE(r.smoothed);
  REQUIRE(r.smooth_failed == 0);
  for (double t : {30.0, 150.0, 300.0}) {
    const std::size_t b = r.bin_at(t);
    REQUIRE(b < r.bins);
    REQUIRE(r.smooth_reached[b] == kRuns);
    for (int q = 0; q < 3; ++q) {
      const double err = r.rms_smooth(b, sim::kSmoothVelocityError + q);
      const double sig = r.rms_smooth(b, sim::kSmoothVelocitySigma + q);
      INFO("t " << t << " s, quantity " << q << " (v, p, bias): error rms " << err << ", sigma rms " << sig);
      REQUIRE(err > 0.0);
      CHECK(sig / err >= 0.7472);
      CHECK(sig / err <= 1.4599);
    }
  }
}
