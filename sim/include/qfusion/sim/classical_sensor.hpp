// Classical accelerometer model (paper eqs 3.6-3.7, plus the usual extras):
//   a_c = (1 + s) a + b_const + b_gm + w,
// b_const a fixed (or drawn) constant bias, b_gm a first-order Gauss-Markov
// bias (sigma, tau) propagated exactly from sample to sample and started from
// its stationary distribution, w white noise per sample; then optional
// quantisation and saturation (clip to +-range, status kSaturated).
#pragma once

#include <cstdint>

#include "qfusion/core/dmath.hpp"
#include "qfusion/hal/events.hpp"
#include "qfusion/sim/rng.hpp"

namespace qfusion::sim {

struct ClassicalSensorConfig {
  double rate_hz = 200.0;           // samples at t_k = t_start + k / rate (integer ns period)
  double white_sigma = 1.4e-3;      // sigma of w per sample [m/s^2] (eq 3.7)
  double const_bias = 1e-3;         // b_const [m/s^2] (unless drawn)
  bool draw_const_bias = false;     // draw b_const ~ N(0, const_bias_sigma^2) instead
  double const_bias_sigma = 1e-3;   // [m/s^2]
  double gm_sigma = 1e-3;           // stationary sigma of b_gm [m/s^2]
  double gm_tau_s = 2000.0;         // correlation time of b_gm [s]
  double scale_factor = 0.0;        // s [-]
  double quantisation = 0.0;        // LSB [m/s^2]; 0 = off
  double range = 2000.0;            // saturation |a_c| [m/s^2]
};

// 1 - e^{-x} for x >= 0 without cancellation for small x.
double one_minus_exp_neg(double x);

class ClassicalSensor {
 public:
  struct Reading {
    double accel = 0.0;        // what the sensor reports [m/s^2]
    std::uint8_t status = 0;   // hal::classical_status bits
    double bias = 0.0;         // b_const + b_gm at this sample [m/s^2]
  };

  // noise_seed feeds w, bias_seed feeds b_const (if drawn) and b_gm.
  ClassicalSensor(const ClassicalSensorConfig& cfg, hal::TimeNs period_ns, std::uint64_t noise_seed,
                  std::uint64_t bias_seed);

  // The reading for true specific force a at the next sample instant. The GM
  // bias is advanced by one period before every sample but the first.
  Reading sample(double a) {
    if (started_) {
      b_gm_ = gm_phi_ * b_gm_ + gm_step_sigma_ * bias_rng_.gaussian();
    }
    started_ = true;
    const double bias = b_const_ + b_gm_;
    double y = (1.0 + cfg_.scale_factor) * a + bias + cfg_.white_sigma * noise_rng_.gaussian();
    if (cfg_.quantisation > 0.0) y = cfg_.quantisation * core::dm::round_half_away(y / cfg_.quantisation);
    std::uint8_t status = 0;
    if (y > cfg_.range) {
      y = cfg_.range;
      status = hal::classical_status::kSaturated;
    } else if (y < -cfg_.range) {
      y = -cfg_.range;
      status = hal::classical_status::kSaturated;
    }
    return Reading{y, status, bias};
  }

  double const_bias() const { return b_const_; }
  double gm_bias() const { return b_gm_; }
  double bias() const { return b_const_ + b_gm_; }
  double gm_phi() const { return gm_phi_; }
  double gm_step_sigma() const { return gm_step_sigma_; }
  const ClassicalSensorConfig& config() const { return cfg_; }

 private:
  ClassicalSensorConfig cfg_{};
  Xoshiro256pp noise_rng_;
  Xoshiro256pp bias_rng_;
  double b_const_ = 0.0;
  double b_gm_ = 0.0;
  double gm_phi_ = 1.0;
  double gm_step_sigma_ = 0.0;
  bool started_ = false;
};

}  // namespace qfusion::sim
