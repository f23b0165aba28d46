// Fringe ambiguity resolution: choose (s, n) for one shot against a prior.
//
// Paper mode is eqs 3.3-3.4 as written: candidates around n_hat_1 and n_hat_2
// computed from the raw classical reading, the nearest one wins, nothing is
// rejected. QFusion mode takes a bias-corrected prior with its variance,
// forms the candidates' likelihoods, computes P(chosen (s, n) wrong) from the
// prior variance and the candidate spacing, gates on it, and checks the
// post-fit residual. Both report the same diagnostics.
#pragma once

#include <cstdint>

#include "qfusion/core/atom_model.hpp"
#include "qfusion/core/config.hpp"
#include "qfusion/core/dmath.hpp"
#include "qfusion/hal/events.hpp"

namespace qfusion::core {

struct Resolution {
  hal::ShotDecision decision = hal::ShotDecision::Accepted;
  std::int8_t branch = 0;
  std::int32_t n = 0;
  double a_q = 0.0;       // unwrapped atom acceleration
  double var_q = 0.0;     // its variance (fringe slope and noise sources)
  double p_wrong = 0.0;   // probability that (s, n) is wrong
  double margin = 0.0;    // log-likelihood ratio best vs runner-up
  double residual = 0.0;  // a_q - a_prior
};

class FringeResolver {
 public:
  // Candidate half-width cap per branch: a prior wider than this many fringes
  // cannot be resolved and is rejected rather than searched partially.
  static constexpr int kMaxHalfWidth = 4;

  FringeResolver() = default;
  FringeResolver(const AtomModel& model, Mode mode, const QuantumNoiseConfig& noise,
                 const ResolverConfig& cfg, double atoms_nominal);

  // signal: normalised S/N; atoms: N of the shot (0 = not reported: the nominal).
  Resolution resolve(double signal, double atoms, double a_prior, double prior_var) const;

  // Variance of the unwrapped a_q for a shot at this signal (m/s^2)^2,
  // the fringe estimate's uncertainty included.
  double measurement_variance(double signal, double atoms) const;
  // Variance of the normalised signal S/N itself from the noise model.
  double signal_variance(double signal, double atoms) const;

  // The fringe offset and contrast from the online estimate, with their
  // covariance (fringe_tracker.hpp).
  void set_fringe(double offset, double contrast, double var_offset, double var_contrast, double cov);
  // What set_fringe last gave (checkpoints: the estimate in use can be older
  // than the tracker's state, which a refused shot has predicted on).
  double fringe_var_offset() const { return var_offset_; }
  double fringe_var_contrast() const { return var_contrast_; }
  double fringe_cov() const { return cov_fringe_; }

  const AtomModel& model() const { return model_; }

  // The candidates a(s, n) around a prior (eq 3.3): branch s = +1, then
  // s = -1; for each, n from n_hat(s) - half_width to n_hat(s) + half_width,
  // n_hat(s) the rounded fringe_float(a_prior, theta, s). Calls
  // visit(s, n, a(s, n)) for each, in that order. resolve() and the fringe
  // re-acquisition's bias search (fringe_reacquisition.hpp) both use it.
  template <class Visit>
  static void for_each_candidate(const AtomModel& m, double a_prior, double theta, int half_width,
                                 Visit&& visit) {
    for (int branch = 1; branch >= -1; branch -= 2) {
      const auto n_hat = static_cast<std::int32_t>(dm::round_half_away(m.fringe_float(a_prior, theta, branch)));
      for (std::int32_t n = n_hat - half_width; n <= n_hat + half_width; ++n) {
        visit(branch, n, m.accel(theta, branch, n));
      }
    }
  }

 private:
  // measurement_variance without the fringe estimate's part.
  double noise_variance(double signal, double atoms) const;

  AtomModel model_{};
  Mode mode_ = Mode::QFusion;
  QuantumNoiseConfig noise_{};
  ResolverConfig cfg_{};
  double atoms_nominal_ = 1.0;
  double var_offset_ = 0.0, var_contrast_ = 0.0, cov_fringe_ = 0.0;
};

// The paper's shot-noise sigma 1/(k_eff T^2 sqrt(N)), or its stated 3.1e-4.
double paper_sigma_q(const AtomModel& model, const QuantumNoiseConfig& noise, double atoms);

}  // namespace qfusion::core
