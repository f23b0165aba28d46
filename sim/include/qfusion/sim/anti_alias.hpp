// The classical sensor's own anti-aliasing low-pass (its analog front end or
// its digitiser's filter, from a datasheet), as the simulator applies it.
//
// An n-th order Butterworth low-pass with its -3 dB cutoff at a fraction of
// the sample rate (so it follows the rate):
//   H(s) = prod_k (-p_k) / (s / w_c - p_k),  p_k = exp(i pi (2k + n - 1) / (2n)), k = 1..n,
// unit gain at DC. Its low-frequency group delay is
//   tau_g = -d arg H / d w at 0 = (1 / w_c) sum_k |Re p_k| = 1 / (w_c sin(pi / (2n)))
// (sqrt(2) / w_c for n = 2).
//
// How the truth passes through it (docs/simulation.md): the vibration tones
// (sinusoids) through the exact complex gain H(f); the slow part of the
// truth (the Gauss-Markov process, corner ~0.1 Hz; the sled's ramps) delayed
// by tau_g. Off (the default) the sensor is an ideal point sampler.
#pragma once

#include <cstdint>

namespace qfusion::sim {

enum class AntiAliasKind : std::uint8_t { None, Butterworth };

struct AntiAliasConfig {
  AntiAliasKind kind = AntiAliasKind::None;
  int order = 2;                 // 1 .. 4
  double cutoff_fraction = 0.25; // -3 dB cutoff / sample rate, in (0, 0.5]
};

// H at one frequency: the real and imaginary parts (a tone A sin(w t + phi)
// comes out as A (re sin(w t + phi) + im cos(w t + phi))).
struct AntiAliasGain {
  double re = 1.0;
  double im = 0.0;
  double amplitude() const;
};

class AntiAliasFilter {
 public:
  AntiAliasFilter() = default;  // off
  AntiAliasFilter(const AntiAliasConfig& cfg, double rate_hz);

  bool on() const { return cfg_.kind != AntiAliasKind::None; }
  const AntiAliasConfig& config() const { return cfg_; }
  double cutoff_hz() const { return cutoff_hz_; }
  // H(i 2 pi f); exactly 1 when off.
  AntiAliasGain gain(double f_hz) const;
  // tau_g above; 0 when off.
  double group_delay_s() const { return group_delay_s_; }

 private:
  AntiAliasConfig cfg_{};
  double cutoff_hz_ = 0.0;
  double group_delay_s_ = 0.0;
  double pole_re_[4] = {};  // the normalised poles p_k
  double pole_im_[4] = {};
};

// Checks a config: nullptr if valid, else what is wrong.
const char* anti_alias_error(const AntiAliasConfig& cfg);

}  // namespace qfusion::sim
