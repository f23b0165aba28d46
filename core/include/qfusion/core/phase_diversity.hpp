// Whether the shots' phases are spread enough for the fringe estimate
// (fringe_tracker.hpp) to tell the fringe's offset from the classical bias.
//
// S/N = O + C sin(phi) with phi = k_eff T^2 a + phi0 from the bias-corrected
// prior: on a still (or steadily accelerating) platform every shot has the
// same phi, and a bias error moves the predicted sin(phi) exactly as an
// offset change moves S/N. The tracker then follows the bias error into O,
// the resolver follows O back into the bias, and the pair walks until the
// fringe is wrong (the 6 h static run: 440 wrong fringes before this). The
// mean resultant length R = |mean e^{i phi}| over the recent shots measures
// the spread: R = e^{-sigma^2 / 2} for Gaussian phases, ~0 for phases
// spread over many fringes. Below kMaxConcentration (sigma > 0.46 rad)
// the shots say what O and C are; above it the estimate is held.
#pragma once

#include <cstdint>

namespace qfusion::core {

class PhaseDiversity {
 public:
  static constexpr int kWindow = 32;          // cumulative mean, then EWMA 1/32
  static constexpr int kMinShots = 8;         // held until this many phases are in
  static constexpr double kMaxConcentration = 0.9;

  void add(double phase);
  bool diverse() const;
  double concentration() const;  // R

  // Checkpoints.
  std::int32_t count() const { return n_; }
  double mean_cos() const { return c_; }
  double mean_sin() const { return s_; }
  void set_state(std::int32_t n, double c, double s) {
    n_ = n;
    c_ = c;
    s_ = s;
  }
  void clear() { *this = PhaseDiversity{}; }

 private:
  std::int32_t n_ = 0;
  double c_ = 0.0, s_ = 0.0;
};

}  // namespace qfusion::core
