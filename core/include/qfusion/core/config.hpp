// Engine configuration: a plain struct whose defaults are the paper's values
// (Wang et al. 2023, sections 3-4), plus a validator that names the offending
// field and its allowed range. Nothing here allocates.
#pragma once

#include <cstdint>

#include "qfusion/core/limits.hpp"

namespace qfusion::core {

// Which fusion method runs.
enum class Mode : std::uint8_t {
  Paper,    // eqs 3.3-3.4 as written: raw nearest a_c, nearest candidate wins
  QFusion,  // window prediction, bias-corrected prior, validation gate, honest R
};

// How the quantum measurement noise is modelled (the simulator offers the same).
enum class QuantumNoise : std::uint8_t {
  Acceleration,  // paper eq 3.2: white noise of sigma_q added to a
  Projection,    // binomial atom projection noise: phase noise ~ 1/sqrt(N)
  Detection,     // additive noise on the normalised signal S/N
};

// Which shot-noise sigma the paper-style model uses.
enum class SigmaChoice : std::uint8_t {
  Formula,  // 1 / (k_eff T^2 sqrt(N)) = 6.2e-4 m/s^2 for the paper's values
  Paper,    // the paper's stated 3.1e-4 m/s^2 (does not follow from its formula)
};

// How two quadrature interferometers are combined (paper Fig. 9).
enum class DualCombine : std::uint8_t {
  // The channel nearest the linear part of its fringe, smaller |S/N - offset|/C
  // (channel_combiner.hpp); for a quadrature pair the paper's |S| < N sqrt(2)/2.
  Switch,
  Weighted,  // resolve both, fuse by inverse variance
};

inline constexpr int kMaxChannels = 2;

struct AtomConfig {
  double wavelength_m = 780e-9;     // lambda
  double half_interrogation_s = 1e-3;  // T
  int channels = 1;                 // 1, or 2 for a quadrature pair
  double phi0_rad[kMaxChannels] = {0.0, 1.5707963267948966};  // initial phase per channel
  double contrast = 1.0;            // C in S/N = offset + C sin(phi)
  double offset = 0.0;              // fringe offset
  double atoms_nominal = 10000.0;   // N used when a readout carries none
};

struct QuantumNoiseConfig {
  QuantumNoise model = QuantumNoise::Acceleration;
  SigmaChoice sigma_choice = SigmaChoice::Formula;
  double paper_sigma = 3.1e-4;      // m/s^2, used with SigmaChoice::Paper
  double detection_sigma = 0.01;    // sigma of additive noise on S/N (Detection model; 1/sqrt(N))
};

struct ClassicalConfig {
  double rate_hz = 200.0;           // nominal sample rate
  double white_sigma = 1.4e-3;      // m/s^2 per sample (eq 3.7)
  double range = kClassicalFullScale;  // |a_c| above this is rejected [m/s^2]
  double max_gap_s = 0.1;           // larger gaps are counted and flagged; shots across them are rejected
  double prediction_sigma = 2e-5;   // m/s^2, interpolation error of the window prediction
  // Floor of the classical stamp jitter [s]; the engine estimates it from
  // the spread of the sample intervals (prior_error.hpp) and uses the larger.
  double timestamp_sigma_s = 0.0;
  // The sensor's group delay [s] (its anti-aliasing filter and digitiser,
  // from the datasheet): sample k stamped t_k measured a(t_k - group_delay_s).
  double group_delay_s = 0.0;
  // Qfusion mode: the window acceleration from the smoother over every
  // sample that carries information about it (window_smoother.hpp) where
  // its model holds; false: the interpolating prediction alone.
  bool window_smoother = true;
  // How far past the window's centre the smoother looks [s]; shots wait for
  // it. Four of its time scales for the paper's scenario (10 ms).
  double smoother_span_s = 0.05;
  // The platform's jerk-walk density q [(m/s^3)^2/s] (dynamics_estimate.hpp);
  // 0 = learnt online from the classical stream.
  double dynamics_q = 0.0;
  // Spike test: a reading more than this from the previous good one is held
  // (a spike) unless the new level persists for 5 samples (a step: the
  // bias moves by it). 0 = off; set it above the platform's largest
  // sample-to-sample change.
  double max_jump = 0.0;            // m/s^2
  // Stuck test: this many bit-identical readings in a row mark the sensor
  // stuck (not used for shots) until the reading changes. 0 = off; needs
  // white noise above the quantisation step.
  int stuck_samples = 0;
};

struct FilterConfig {
  double const_bias_sigma0 = 1e-2;  // initial sigma of the random-constant bias
  double gm_sigma = 1e-3;           // Gauss-Markov bias sigma (eq 3.6)
  double gm_tau_s = 2000.0;         // Gauss-Markov time constant
  // On by default in qfusion mode (docs/RESULTS.md: no cost on the nominal
  // scenario, needed at 100 ppm); paper_config() turns it off.
  bool estimate_scale_factor = true;
  // Initial sigma of the scale-factor error; without the state, the sigma of
  // the unmodelled scale factor that the prior's variance carries.
  double scale_factor_sigma0 = 1e-3;
  double innovation_gate_sigma = 5.0; // reject |innovation| > gate * sqrt(S); 0 disables
  double converged_sigma = 1e-4;    // bias sigma below which kBiasConverged is set
  // Time constant [s] over which the acceleration output follows the
  // filter's bias (a first-order blend, engine_output.cpp): each shot's
  // correction reaches the output gradually instead of as a step, so the
  // steps' noise leaves the output's Allan deviation at tau well below it.
  // Velocity and position integrate the filter's own bias, unchanged. The
  // output sigma carries the blend's known lag (docs/method.md, "The
  // output's short-term stability"). 0 = off: the output steps with b.
  // Qfusion mode only; paper_config() sets 0.
  double output_bias_tau_s = 100.0;
};

struct ResolverConfig {
  double max_p_wrong = 1e-6;        // validation gate on P((s, n) wrong)
  double residual_sigma = 5.0;      // post-fit residual check, in sigma of the prior
  double min_slope = 0.05;          // |cos(phi)| below this: shot near a fringe peak
  int paper_search_halfwidth = 1;   // paper mode: n_hat-1 .. n_hat+1 for each branch
  // Fringe re-acquisition (qfusion mode): after this many consecutive
  // residual / innovation-gate refusals the engine searches the bias
  // offsets within reacquire_range of its estimate for the one under which
  // all of those shots fit a fringe; a unique fit (chi^2 margin over the
  // runner-up >= 2 ln(1 / max_p_wrong)) moves the bias there and re-inflates
  // the covariance. While two or more refusals are pending, shots that fit
  // the (suspect) prior are refused too. 0 = off, else 3 .. 32.
  int reacquire_after = 8;
  // Half-width of the bias search [m/s^2]; below half a fringe period
  // (0.195 m/s^2 for the paper's sensor) no whole-fringe alias is in range.
  double reacquire_range = 0.15;
};

// Online fringe offset and contrast (qfusion mode, fringe_tracker.hpp); the
// starting values are atom.offset and atom.contrast.
struct FringeTrackConfig {
  bool estimate = true;
  // The shots' phases come from the prior, whose errors are correlated from
  // shot to shot (they are the bias estimate's): the estimate costs 2.6 % of
  // the nominal fused velocity RMS at these settings, and the rate's random
  // walk is what lets it follow the onset of a drift (docs/method.md,
  // "Fringe offset and contrast").
  double offset_sigma0 = 0.02;      // initial sigma of the offset
  double contrast_sigma0 = 0.02;    // initial sigma of the contrast
  double rate_sigma0 = 2e-4;        // initial sigma of their drift rates [1/s]
  double drift_sigma = 1e-5;        // random walk of offset and contrast [1/sqrt(s)]
  double rate_drift_sigma = 3e-7;   // random walk of the rates [1/s^1.5]
  double max_phase_sigma = 0.1;     // shots with a vaguer prior phase are skipped [rad]
};

struct TimingConfig {
  double readout_timeout_s = 0.5;   // trigger without readout after this: MissingReadout
  double min_trigger_period_s = 0.2;  // closer edges are glitches
  double max_readout_latency_s = 0.5; // readout later than this after its trigger: rejected
  double aiding_timeout_s = 10.0;   // no accepted shot for this long: kNoQuantumAiding
  // Floor of the trigger stamp jitter [s]; the engine estimates it from the
  // spread of the trigger intervals and uses the larger.
  double trigger_sigma_s = 0.0;
};

struct EngineConfig {
  Mode mode = Mode::QFusion;
  DualCombine dual = DualCombine::Weighted;
  AtomConfig atom{};
  QuantumNoiseConfig quantum{};
  ClassicalConfig classical{};
  FilterConfig filter{};
  ResolverConfig resolver{};
  FringeTrackConfig fringe{};
  TimingConfig timing{};
};

// The paper's configuration: paper method, paper noise model, one sensor.
EngineConfig paper_config();

// Result of validation: ok, or the field that is wrong and its allowed range.
struct ConfigError {
  bool ok = true;
  const char* field = "";   // dotted path, e.g. "atom.half_interrogation_s"
  const char* rule = "";    // the allowed range in words
  double value = 0.0;       // the offending value
};

ConfigError validate(const EngineConfig& cfg);

}  // namespace qfusion::core
