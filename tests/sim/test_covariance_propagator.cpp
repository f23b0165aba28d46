// The covariance propagator is an independent re-derivation of the filter's
// model (covariance_propagator.hpp): on the bias states it must agree with
// the filter's own covariance, computed by core::BiasFilter's separate code,
// through the same predictions and updates. (tests/sim/propagator_symbols.sh
// checks that its object file calls none of the filter's code.)
//
// Tolerance: both are exact discretisations of the same model. The filter's
// Gauss-Markov step is phi^2 P + sigma^2 (1 - phi^2); the propagator's noise
// integral is 8-point Gauss-Legendre of an exponential over a panel of at
// most 10 s, with b h <= 5e-3 here, whose error is below 1e-20 relative.
// What remains is rounding: about 20 operations per step, 40 steps, 1e-16
// each, so 1e-12 relative is a bound with margin (a model difference such as
// a factor 2 in the driving noise shows up at 1e-3 or more).
#include <catch2/catch.hpp>

#include <cmath>

#include "qfusion/core/bias_filter.hpp"
#include "qfusion/core/config.hpp"
#include "qfusion/sim/covariance_propagator.hpp"

using namespace qfusion;

namespace {

double bias_var(sim::CovariancePropagator& p, hal::TimeNs t) {
  double out[sim::kPredFields];
  p.sigmas_sq_at(t, out);
  return out[sim::kPredBias];
}

}  // namespace

TEST_CASE("the propagator and the filter, derived apart, agree on the bias variance", "[sim][propagator]") {
  for (core::Mode mode : {core::Mode::Paper, core::Mode::QFusion}) {
    CAPTURE(static_cast<int>(mode));
    core::EngineConfig ec = mode == core::Mode::Paper ? core::paper_config() : core::EngineConfig{};
    ec.filter.gm_tau_s = 200.0;  // a short time constant: the GM part moves within the test
    ec.filter.output_bias_tau_s = 0.0;  // the filter's own variance (the blend's lag: below)
    core::BiasFilter filter(ec.filter);
    sim::CovariancePropagator prop(ec);
    prop.reset();
    REQUIRE(bias_var(prop, 0) == Approx(filter.bias_variance()).epsilon(1e-15));
    hal::TimeNs t = 0;
    for (int k = 0; k < 40; ++k) {
      const hal::TimeNs step = 500'000'000 + 37'000'000 * (k % 5);  // uneven shot spacing
      t += step;
      filter.predict(static_cast<double>(step) * 1e-9);
      const double hph = filter.bias_variance();
      // The engine's R for this shot, and the status it reports: in paper
      // mode R = quantum^2 + prior^2; in qfusion mode the prior sigma
      // carries the filter's own H P H^T, which the propagator takes out.
      const double q = 3e-4 * (1.0 + 0.1 * (k % 3)), c = 2e-4;
      hal::ShotStatus st{};
      st.a_quantum_sigma = q;
      st.a_prior_sigma = mode == core::Mode::Paper ? c : std::sqrt(c * c + hph);
      const double r = q * q + c * c;
      REQUIRE(bias_var(prop, t) == Approx(hph).epsilon(1e-12));
      filter.update(0.0, 0.0, r, 0.0);
      prop.update_at(t, st);
      CHECK(bias_var(prop, t) == Approx(filter.bias_variance()).epsilon(1e-12));
      // Between shots too (from a copy: the propagator's own time stays).
      CHECK(bias_var(prop, t + 250'000'000) > bias_var(prop, t));
      CHECK(prop.time_ns() == t);
    }
    // Converged well below the prior: the comparison was not vacuous.
    CHECK(filter.bias_variance() < 0.05 * (ec.filter.const_bias_sigma0 * ec.filter.const_bias_sigma0));
  }
}

TEST_CASE("with the output blend the bias prediction adds the lag variance of the corrections",
          "[sim][propagator][output_blend]") {
  // V_d = 0 at the first accepted shot, + (H P H^T)^2 / S at every later
  // one (the variance of the filter's correction, H P^- H^T before the
  // update), times e^{-2h/T} over h: recomputed here from the filter's
  // own numbers, which agree with the propagator's to 1e-12 (above).
  core::EngineConfig ec{};
  ec.filter.gm_tau_s = 200.0;
  const double tau = 30.0;
  ec.filter.output_bias_tau_s = tau;
  core::BiasFilter filter(ec.filter);
  sim::CovariancePropagator prop(ec);
  prop.reset();
  double v_d = 0.0;
  hal::TimeNs t = 0;
  for (int k = 0; k < 40; ++k) {
    const hal::TimeNs step = 500'000'000 + 37'000'000 * (k % 5);
    t += step;
    filter.predict(static_cast<double>(step) * 1e-9);
    v_d *= std::exp(-2.0 * static_cast<double>(step) * 1e-9 / tau);
    const double hph = filter.bias_variance();
    const double q = 3e-4, c = 2e-4, r = q * q + c * c;
    hal::ShotStatus st{};
    st.a_quantum_sigma = q;
    st.a_prior_sigma = std::sqrt(c * c + hph);
    CHECK(bias_var(prop, t) == Approx(hph + v_d).epsilon(1e-11));
    v_d = k == 0 ? 0.0 : v_d + hph * hph / (hph + r);
    filter.update(0.0, 0.0, r, 0.0);
    prop.update_at(t, st);
    CHECK(bias_var(prop, t) == Approx(filter.bias_variance() + v_d).epsilon(1e-11));
    // Between shots the lag variance decays, the filter's grows.
    const hal::TimeNs h = 400'000'000;
    core::BiasFilter ahead = filter;
    ahead.predict(static_cast<double>(h) * 1e-9);
    CHECK(bias_var(prop, t + h) ==
          Approx(ahead.bias_variance() + v_d * std::exp(-2.0 * static_cast<double>(h) * 1e-9 / tau)).epsilon(1e-11));
  }
  // Not vacuous: the lag is a visible part of the prediction.
  CHECK(v_d > 0.2 * filter.bias_variance());
}
