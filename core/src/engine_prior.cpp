// The shot's classical prior (engine.cpp's process_shot): the filter moved
// to the window's centre, the window's classical acceleration (paper: the
// nearest sample; qfusion: the window prediction, from the smoother where
// its model holds) with its error budget (prior_error.hpp), and the bias-
// and scale-corrected prior the resolver searches around.
#include "qfusion/core/engine.hpp"

namespace qfusion::core {

using hal::TimeNs;

Engine::Prior Engine::make_prior(TimeNs t0) {
  Prior pr;
  const TimeNs t_mid = t0 + two_T_ns_ / 2;
  if (filter_started_) {
    if (t_mid > filter_t_) {
      filter_.predict(static_cast<double>(t_mid - filter_t_) * 1e-9, t_mid);
      filter_t_ = t_mid;
    }
  } else {
    filter_started_ = true;
    filter_t_ = t_mid;
  }

  WindowPrediction wp;
  double a_c = 0.0;
  if (cfg_.mode == Mode::Paper) {
    wp = ring_.nearest(t_mid + delay_ns_, max_gap_ns_);  // the raw a_c of eq 3.3
    pr.var_c = classical_var_;
    a_c = wp.accel;
  } else {
    wp = ring_.predict_window(t0 + delay_ns_, two_T_ns_, max_gap_ns_, window_order_);
    if (wp.evicted) ++counters_.shots_window_evicted;
    if (!wp.ok) return pr;
    const double ps = cfg_.classical.prediction_sigma;
    PriorErrorInputs in;
    in.white_var = classical_var_;
    // Until the stamps' spread is known, a stamp anywhere in its sample
    // period (sigma = period / sqrt(12)); the trigger's floor is configured.
    in.stamp_var = classical_jitter_.variance(cfg_.classical.timestamp_sigma_s, unknown_stamp_sigma_s_);
    in.trigger_var = trigger_jitter_.variance(cfg_.timing.trigger_sigma_s, 0.0);
    if (!cfg_.filter.estimate_scale_factor) {
      in.scale_var = cfg_.filter.scale_factor_sigma0 * cfg_.filter.scale_factor_sigma0;
    }
    in.accel = wp.accel;
    pr.errors = window_error(ring_, wp, in);
    pr.var_c = classical_var_ * wp.weight_sq_sum + ps * ps + pr.errors.total();
    a_c = wp.accel;
    if (smooth_window_) smooth_prior(t0, in, a_c, pr);
  }
  if (!wp.ok) {
    if (wp.evicted && cfg_.mode == Mode::Paper) ++counters_.shots_window_evicted;
    return pr;
  }
  pr.ok = true;
  pr.a_c_raw = a_c;
  if (cfg_.mode == Mode::Paper) {
    pr.a_prior = a_c;
    pr.var_prior = pr.var_c;
  } else {
    // Bias- and scale-corrected prior: a = (a_c - b) / (1 + s).
    const double g = 1.0 + filter_.scale_factor();
    pr.a_prior = (a_c - filter_.bias()) / g;
    pr.var_prior = (filter_.measurement_prediction_variance(pr.a_prior) + pr.var_c) / (g * g);
  }
  return pr;
}

void Engine::smooth_prior(TimeNs t0, const PriorErrorInputs& in, double& a_c, Prior& pr) {
  if (cfg_.classical.dynamics_q <= 0.0 && dynamics_.ready()) {
    smoother_.set_q(smoother_q(dynamics_.q(), smoother_.q(), smoother_floor_q_));
  }
  // A bend the interpolation's own terms see is a signal the local model
  // may not hold for: the interpolating prediction stands.
  if (pr.errors.unresolved > 0.0) return;
  const SmoothedWindow sw = smoother_.predict(ring_, t0 + delay_ns_ + two_T_ns_ / 2);
  if (!sw.ok) return;
  const double ps = cfg_.classical.prediction_sigma;
  const double timing = pr.errors.slope_sq * (in.stamp_var * sw.white_factor + in.trigger_var);
  const double var_c = sw.var + ps * ps + timing + pr.errors.scale;
  if (!(var_c < pr.var_c)) return;
  a_c = sw.accel;
  pr.var_c = var_c;
  pr.errors.timing = timing;
  ++counters_.shots_window_smoothed;
}

}  // namespace qfusion::core
