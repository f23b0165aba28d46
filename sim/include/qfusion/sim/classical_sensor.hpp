// Classical accelerometer model (paper eqs 3.6-3.7, plus the usual extras):
//   a_c = (1 + s) a + b_const + b_gm + w,
// b_const a fixed (or drawn) constant bias, b_gm a first-order Gauss-Markov
// bias (sigma, tau) propagated exactly from sample to sample and started from
// its stationary distribution, w Gaussian white noise per sample; then
// optional quantisation and saturation (clip to +-range, status kSaturated).
//
// The Gauss-Markov step b1 = phi b0 + sigma sqrt(1 - phi^2) e is driven by a
// uniform e of unit variance (sqrt(3) U(-1, 1)) rather than a Gaussian: the
// process then has exactly the Gauss-Markov mean and covariance at every
// sample; its stationary law, a weighted sum of (1 + phi^2) / (1 - phi^2)
// = 4e5 effective steps (200 Hz, tau = 2000 s), is Gaussian to within an
// excess kurtosis of -1.2 (1 - phi^2) / (1 + phi^2) = -3e-6. The uniform
// costs a third of a Gaussian deviate, and this draw is one of four per
// sample. The start b_gm(0) is a Gaussian draw.
#pragma once

#include <cstddef>
#include <cstdint>

#include "qfusion/core/config.hpp"
#include "qfusion/core/dmath.hpp"
#include "qfusion/core/limits.hpp"
#include "qfusion/hal/events.hpp"
#include "qfusion/sim/anti_alias.hpp"
#include "qfusion/sim/rng.hpp"

namespace qfusion::sim {

// The rate, noise and bias model default to what the engine assumes
// (core::EngineConfig), so a default scenario matches a default engine.
struct ClassicalSensorConfig {
  double rate_hz = core::ClassicalConfig{}.rate_hz;          // samples at t_k = t_start + k / rate (integer ns period)
  double white_sigma = core::ClassicalConfig{}.white_sigma;  // sigma of w per sample [m/s^2] (eq 3.7)
  double const_bias = 1e-3;         // b_const [m/s^2] (unless drawn)
  bool draw_const_bias = false;     // draw b_const ~ N(0, const_bias_sigma^2) instead
  double const_bias_sigma = 1e-3;   // [m/s^2]
  double gm_sigma = core::FilterConfig{}.gm_sigma;  // stationary sigma of b_gm [m/s^2]
  double gm_tau_s = core::FilterConfig{}.gm_tau_s;  // correlation time of b_gm [s]
  double scale_factor = 0.0;        // s [-]
  double quantisation = 0.0;        // LSB [m/s^2]; 0 = off
  double range = core::kClassicalFullScale;  // saturation |a_c| [m/s^2]
  // Timestamp error: each sample is taken on the nominal grid but stamped
  // t + U(-jitter, +jitter) (integer ns, its own random stream); 0 = off.
  double timestamp_jitter_s = 0.0;  // [s], below half the sample period
  // The sensor's own anti-aliasing low-pass (off: an ideal point sampler).
  // The scenario applies it to the truth before sampling (anti_alias.hpp).
  AntiAliasConfig anti_alias{};
};

// The default rate (core::ClassicalConfig) at which white_sigma is quoted.
inline constexpr double kReferenceRateHz = core::ClassicalConfig{}.rate_hz;

// The same physical sensor at another rate: the white noise keeps its
// density, so sigma per sample scales with sqrt(rate_new / rate_old); the
// filter's cutoff is a fraction of the rate and so follows it. Everything
// else per sample (the bias's step) follows from the period by itself.
void set_classical_rate(ClassicalSensorConfig& c, double rate_hz);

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
      b_gm_ = gm_phi_ * b_gm_ + gm_step_uniform_ * bias_rng_.signed_uniform();
    }
    started_ = true;
    return reading(a, noise_rng_.gaussian());
  }

  // The readings for n consecutive samples, bit-identical to n calls of
  // sample() (the deviates are drawn in batches).
  void sample_block(const double* a, std::size_t n, Reading* out);

  // Draw-ahead form of sample_block for a caller's own loop: prepare(n)
  // draws the deviates of the next n <= kBatch samples, then n calls of
  // take(a) give the readings n calls of sample() would.
  static constexpr std::size_t kBatch = 256;
  void prepare(std::size_t n) {
    const std::size_t nb = started_ || n == 0 ? n : n - 1;
    bias_rng_.signed_uniforms(zb_, nb);
    noise_rng_.gaussians(zn_, n);
    kb_ = 0;
    kn_ = 0;
  }
  Reading take(double a) {
    if (started_) b_gm_ = gm_phi_ * b_gm_ + gm_step_uniform_ * zb_[kb_++];
    started_ = true;
    return reading(a, zn_[kn_++]);
  }
  // take() for n samples at once: a[k * stride] in, out[k * stride] written
  // through `put(out_k, reading)`; the sensor state and its constants stay in
  // registers (put's stores cannot alias them), and the first sample of the
  // run, which does not advance the bias, is peeled off the loop.
  template <class In, class Put>
  void take_block(std::size_t n, In in, Put put) {
    double b = b_gm_;
    std::size_t kb = kb_, kn = kn_;
    const double bc = b_const_, phi = gm_phi_, su = gm_step_uniform_;
    const Model m = model();
    std::size_t k = 0;
    if (!started_ && n > 0) {
      put(0, m.reading(in(0), zn_[kn++], bc + b));
      started_ = true;
      k = 1;
    }
    for (; k < n; ++k) {
      b = phi * b + su * zb_[kb++];
      put(k, m.reading(in(k), zn_[kn++], bc + b));
    }
    b_gm_ = b;
    kb_ = kb;
    kn_ = kn;
  }

  double const_bias() const { return b_const_; }
  double gm_bias() const { return b_gm_; }
  double bias() const { return b_const_ + b_gm_; }
  double gm_phi() const { return gm_phi_; }
  double gm_step_sigma() const { return gm_step_sigma_; }
  const ClassicalSensorConfig& config() const { return cfg_; }

 private:
  // What turns (a, z, bias) into a reading, as values a loop can hold.
  struct Model {
    double gain, white_sigma, quantisation, range;
    Reading reading(double a, double z, double bias) const {
      double y = gain * a + bias + white_sigma * z;
      if (quantisation > 0.0) y = quantisation * core::dm::round_half_away(y / quantisation);
      std::uint8_t status = 0;
      if (y > range) {
        y = range;
        status = hal::classical_status::kSaturated;
      } else if (y < -range) {
        y = -range;
        status = hal::classical_status::kSaturated;
      }
      return Reading{y, status, bias};
    }
  };
  Model model() const { return Model{1.0 + cfg_.scale_factor, cfg_.white_sigma, cfg_.quantisation, cfg_.range}; }
  // The reading at the current bias for true a and white-noise deviate z.
  Reading reading(double a, double z) const { return model().reading(a, z, b_const_ + b_gm_); }

  ClassicalSensorConfig cfg_{};
  Xoshiro256pp noise_rng_;
  Xoshiro256pp bias_rng_;
  double b_const_ = 0.0;
  double b_gm_ = 0.0;
  double gm_phi_ = 1.0;
  double gm_step_sigma_ = 0.0;
  double gm_step_uniform_ = 0.0;  // gm_step_sigma_ * sqrt(3): the half-width of the uniform drive
  bool started_ = false;
  double zn_[kBatch] = {};  // batch of white-noise deviates
  double zb_[kBatch] = {};  // batch of bias drives (signed uniforms)
  std::size_t kn_ = 0;      // next of zn_ / zb_ for take()
  std::size_t kb_ = 0;
};

}  // namespace qfusion::sim
