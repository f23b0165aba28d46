// The errors of a shot's classical window prediction beyond the white noise
// sigma_c^2 sum w^2 (classical_window.hpp), so that the prior's variance
// contains every error the prior has (docs/method.md, "The prior's error
// budget"). Each is estimated online from the streams themselves:
//   unresolved signal  linear interpolation between samples h apart misses
//                      -a''/2 (t - ta)(tb - t) of the signal; a'' from the
//                      divided second differences around the window, less
//                      what the white noise and the stamp jitter put there;
//                      the cubic order (classical_window.hpp) misses
//                      a''''/24 prod_j (t - t_j), a'''' from the fourth
//                      divided differences, less the same;
//   timing             a sample stamped delta off reads a' delta off: the
//                      classical stamps' jitter times sum w^2, and the
//                      trigger stamp's jitter, each from the spread of its
//                      stream's intervals (StampJitter);
//   scale factor       sigma_s |a| when the filter does not estimate it.
#pragma once

#include "qfusion/core/classical_window.hpp"

namespace qfusion::core {

// Jitter of a nominally periodic stream's time stamps, from the spread of
// its intervals: var(t_k+1 - t_k) = 2 sigma^2 for independent stamp errors.
// Intervals far from the running mean (a lost sample, a burst) are skipped.
class StampJitter {
 public:
  void add(hal::TimeNs interval_ns);
  // sigma^2 [s^2], at least floor_s^2; until enough intervals are seen,
  // unknown_s^2 (at least the floor).
  double variance(double floor_s, double unknown_s) const;
  void clear() { *this = StampJitter{}; }

  // Checkpoints (checkpoint.hpp): the intervals seen (up to the warm-up
  // count), their mean [s] and variance [s^2].
  int count() const { return n_; }
  double mean_s() const { return mean_s_; }
  double var_s2() const { return var_s2_; }
  bool skip_next() const { return skip_next_; }
  void set_state(int n, double mean_s, double var_s2, bool skip_next) {
    n_ = n;
    mean_s_ = mean_s;
    var_s2_ = var_s2;
    skip_next_ = skip_next;
  }

 private:
  static constexpr int kWarmup = 256;  // cumulative mean until then, then EWMA 1/256
  static constexpr int kMinIntervals = 16;
  int n_ = 0;
  double mean_s_ = 0.0;
  double var_s2_ = 0.0;
  bool skip_next_ = false;
};

struct PriorErrorInputs {
  double white_var = 0.0;    // sigma_c^2 of one sample
  double stamp_var = 0.0;    // classical stamp jitter sigma^2 [s^2]
  double trigger_var = 0.0;  // trigger stamp jitter sigma^2 [s^2]
  double scale_var = 0.0;    // unmodelled scale-factor sigma^2 (0: the filter estimates it)
  double accel = 0.0;        // |a| of the window, for the scale-factor term
};

struct PriorErrorTerms {
  double unresolved = 0.0;  // interpolation error of the window [(m/s^2)^2]
  double timing = 0.0;
  double scale = 0.0;
  double slope_sq = 0.0;  // mean square slope around the window [(m/s^3)^2], for timing terms
  double total() const { return unresolved + timing + scale; }
};

// The error terms of the window prediction wp (from ring.predict_window).
PriorErrorTerms window_error(const ClassicalRing& ring, const WindowPrediction& wp, const PriorErrorInputs& in);

// Per sample: defined here so the engine inlines it.
inline void StampJitter::add(hal::TimeNs interval_ns) {
  const double dt = static_cast<double>(interval_ns) * 1e-9;
  if (!(dt > 0.0)) return;
  // A moved, lost or extra event is not jitter: from the second interval on,
  // those far from the running mean are skipped, and the one after (it
  // starts at the odd event) too.
  if (n_ >= 1 && (dt > 1.5 * mean_s_ || dt < 0.5 * mean_s_)) {
    skip_next_ = true;
    return;
  }
  if (skip_next_) {
    skip_next_ = false;
    return;
  }
  // After the warm-up the weight is a constant (no division per sample).
  double alpha = 1.0 / static_cast<double>(kWarmup);
  if (n_ < kWarmup) alpha = 1.0 / static_cast<double>(++n_);
  const double d = dt - mean_s_;
  mean_s_ += alpha * d;
  // Each square is capped at 16 variances once the estimate stands (a 4 sigma
  // Huber clip: under 0.1 % low for Gaussian jitter, none for bounded jitter),
  // so one stray interval cannot inflate it for the EWMA's 256 intervals.
  double sq = d * (dt - mean_s_);
  if (n_ > kMinIntervals && sq > 16.0 * var_s2_) sq = 16.0 * var_s2_;
  var_s2_ += alpha * (sq - var_s2_);
}

}  // namespace qfusion::core
