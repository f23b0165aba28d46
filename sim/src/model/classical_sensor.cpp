#include "qfusion/sim/classical_sensor.hpp"

#include "qfusion/core/dmath.hpp"

namespace qfusion::sim {

namespace dm = core::dm;

double one_minus_exp_neg(double x) {
  if (x > 0.5) return 1.0 - dm::exp(-x);
  // x - x^2/2! + x^3/3! - ...: alternating, terms fall by at least x/2 < 1/4.
  double term = x;
  double sum = 0.0;
  for (int k = 1; k < 40; ++k) {
    sum += term;
    term *= -x / static_cast<double>(k + 1);
    if ((term < 0.0 ? -term : term) < 1e-18 * sum) break;
  }
  return sum;
}

void set_classical_rate(ClassicalSensorConfig& c, double rate_hz) {
  c.white_sigma *= dm::sqrt(rate_hz / c.rate_hz);
  c.rate_hz = rate_hz;
}

ClassicalSensor::ClassicalSensor(const ClassicalSensorConfig& cfg, hal::TimeNs period_ns,
                                 std::uint64_t noise_seed, std::uint64_t bias_seed)
    : cfg_(cfg), noise_rng_(noise_seed), bias_rng_(bias_seed) {
  b_const_ = cfg.draw_const_bias ? cfg.const_bias_sigma * bias_rng_.gaussian() : cfg.const_bias;
  // Exact first-order GM step over dt: b1 = phi b0 + sigma sqrt(1 - phi^2) z.
  const double dt = static_cast<double>(period_ns) * 1e-9;
  const double x = dt / cfg.gm_tau_s;
  gm_phi_ = dm::exp(-x);
  gm_step_sigma_ = cfg.gm_sigma * dm::sqrt(one_minus_exp_neg(2.0 * x));
  gm_step_uniform_ = gm_step_sigma_ * dm::sqrt(3.0);
  b_gm_ = cfg.gm_sigma * bias_rng_.gaussian();  // stationary start
}

void ClassicalSensor::sample_block(const double* a, std::size_t n, Reading* out) {
  while (n > 0) {
    const std::size_t m = n < kBatch ? n : kBatch;
    // Every sample but the very first advances the bias first.
    const std::size_t nb = started_ ? m : m - 1;
    bias_rng_.signed_uniforms(zb_, nb);
    noise_rng_.gaussians(zn_, m);
    std::size_t kb = 0;
    for (std::size_t k = 0; k < m; ++k) {
      if (started_) b_gm_ = gm_phi_ * b_gm_ + gm_step_uniform_ * zb_[kb++];
      started_ = true;
      out[k] = reading(a[k], zn_[k]);
    }
    a += m;
    out += m;
    n -= m;
  }
}

}  // namespace qfusion::sim
