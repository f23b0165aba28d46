// Fringe re-acquisition (qfusion mode, resolver.reacquire_after > 0): the run
// of refused shots, the suspect-prior rule, and the bias search that finds
// the offset under which a whole run fits a fringe (docs/faults.md).
//
// Two or more residual / innovation refusals in a row make the prior
// suspect: a shot that happens to fit it is refused too, until the search
// re-acquires or kVindicate shots in a row fit it (the refusals were noise).
// After reacquire_after refusals the search runs; without a unique fit the
// oldest refusal is dropped and the run keeps growing from there.
#pragma once

#include <array>
#include <cstdint>

#include "qfusion/core/config.hpp"
#include "qfusion/core/fringe_resolver.hpp"

namespace qfusion::core {

// What the search needs of one refused shot.
struct RefusedShot {
  double a_c_raw = 0.0;  // classical window prediction (uncorrected)
  double var_c = 0.0;    // its variance
  double signal = 0.0;   // the shot's normalised signal on `channel`
  double atoms = 0.0;
  int channel = 0;
};

class FringeReacquisition {
 public:
  static constexpr int kMaxStreak = 32;  // the largest reacquire_after
  static constexpr int kVindicate = 3;   // fits in a row that clear a suspect prior

  FringeReacquisition() = default;
  FringeReacquisition(Mode mode, const ResolverConfig& cfg);

  bool enabled() const { return enabled_; }
  // Between a detected offset (a classical step, or a search hit) and the
  // next accepted shot: flagged kReacquiring, and no prior is suspect.
  bool reacquiring() const { return reacquiring_; }
  void begin() { reacquiring_ = true; }

  // The suspect-prior rule for a shot that fits the prior: true = refuse it.
  bool refuse_fit();
  // An accepted shot ends the run and the re-acquisition.
  void on_accepted();
  // A residual / innovation refusal (counts against the fits in a row).
  void on_refusal() { suspect_fits_ = 0; }
  // Adds a refused shot to the run; when the run is full, searches it
  // (bias b0 and scale factor of the filter now). True with bias_out when a
  // unique fit was found: the run is cleared and re-acquisition begins.
  bool add(const RefusedShot& r, double b0, double scale, const FringeResolver* resolvers, double& bias_out);

  // Hypotheses: the bias under which the first refused shot sits exactly on
  // one of its candidates (FringeResolver::for_each_candidate), within
  // reacquire_range of b0; each scored by fit_chi2. Taken when the best is
  // within ~2 sigma per shot and the runner-up is less likely by the
  // resolver's own bound: exp(-(second - best) / 2) <= max_p_wrong.
  bool search_bias(double b0, double scale, const FringeResolver* resolvers, double& bias_out) const;
  // chi^2 of the other refused shots under bias b: each one's distance from
  // (a_c - b)/g to its nearest candidate, over its variance.
  double fit_chi2(double b, double g, const FringeResolver* resolvers) const;

  int streak() const { return refusal_streak_; }

 private:
  bool enabled_ = false;
  ResolverConfig cfg_{};
  std::array<RefusedShot, kMaxStreak> streak_{};
  int refusal_streak_ = 0;
  int suspect_fits_ = 0;
  bool reacquiring_ = false;
};

}  // namespace qfusion::core
