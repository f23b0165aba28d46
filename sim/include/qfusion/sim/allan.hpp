// Overlapping Allan deviation of a rate signal (here an acceleration error)
// sampled at tau0, streamed: push() one sample at a time, then evaluate at
// any averaging factors m (tau = m tau0).
//
// Estimator (IEEE Std 1293-2018 Annex C / IEEE Std 952; NIST SP 1065 eq 14),
// for N rate samples y_i and the cumulative sums X_k = sum_{i<k} y_i:
//
//   AVAR(m) = sum_{j=0}^{N-2m} (X_{j+2m} - 2 X_{j+m} + X_j)^2 / (2 m^2 (N - 2m + 1))
//
// (X_{j+2m} - X_{j+m})/m and (X_{j+m} - X_j)/m are the means of two adjacent
// m-sample blocks, so each term is half the squared difference of adjacent
// averages; every start j is used (overlapping). Memory: X at the base rate,
// one double per sample, preallocated (4.3 M samples for 6 h at 200 Hz =
// 35 MB). Precision: X is accumulated with Neumaier compensation about the
// first sample (AVAR does not see a constant offset), so the stored X carry
// no round-off beyond their own last bit however long the run.
//
// Confidence: AVAR_hat edf / AVAR ~ chi-square(edf), with the equivalent
// degrees of freedom of the overlapping estimator from the simple
// approximations of Howe, Allan & Barnes (1981), tabulated in NIST SP 1065
// (Riley 2008, Table 5), N_x = N + 1 phase points:
//   white PM    (N_x + 1)(N_x - 2m) / (2 (N_x - m))
//   flicker PM  exp( sqrt( ln((N_x - 1)/(2m)) ln((2m + 1)(N_x - 1)/4) ) )
//   white FM    (3 (N_x - 1)/(2m) - 2 (N_x - 2)/N_x) 4m^2 / (4m^2 + 5)
//   flicker FM  2 (N_x - 2)/(2.3 N_x - 4.9) for m = 1, 5 N_x^2 / (4m (N_x + 3m)) for m >= 2
//   RW FM       (N_x - 2)/m ((N_x - 1)^2 - 3m (N_x - 1) + 4m^2) / (N_x - 3)^2
// ("FM" because the rate y plays the role of fractional frequency: white
// acceleration noise is "white FM", the angle/velocity random walk of IEEE
// 1293). The chi-square quantiles are Wilson-Hilferty's.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace qfusion::sim {

enum class AllanNoise : int { WhitePM = 0, FlickerPM, WhiteFM, FlickerFM, RandomWalkFM };
const char* to_string(AllanNoise n);

// Equivalent degrees of freedom of the overlapping AVAR for n_rate samples
// and averaging factor m (formulas above, n_x = n_rate + 1). Never below 1.
double allan_edf(AllanNoise noise, std::uint64_t n_rate, std::uint64_t m);

// Wilson-Hilferty chi-square quantile at the standard-normal quantile z.
double chi2_quantile(double nu, double z);

struct AllanPoint {
  std::uint64_t m = 0;
  double tau = 0.0;      // m tau0 [s]
  double avar = 0.0;
  double adev = 0.0;
  std::uint64_t terms = 0;  // N - 2m + 1
  AllanNoise noise = AllanNoise::WhiteFM;  // noise type the edf assumes
  double edf = 0.0;
  double adev_lo = 0.0;  // central 68.3 % (1-sigma) interval of the true ADEV
  double adev_hi = 0.0;
};

class AllanAccumulator {
 public:
  // capacity: the number of samples expected; push() beyond it still works
  // (the vector grows), within it nothing allocates.
  AllanAccumulator(double tau0_s, std::size_t capacity);

  void push(double y) {
    if (n_ == 0) ref_ = y;
    // Neumaier-compensated X_{n+1} = X_n + (y - ref).
    const double v = y - ref_;
    const double t = sum_ + v;
    if ((sum_ < 0.0 ? -sum_ : sum_) >= (v < 0.0 ? -v : v)) {
      comp_ += (sum_ - t) + v;
    } else {
      comp_ += (v - t) + sum_;
    }
    sum_ = t;
    x_.push_back(sum_ + comp_);
    ++n_;
  }

  std::uint64_t size() const { return n_; }
  double tau0() const { return tau0_; }
  double mean() const;  // of the pushed samples

  // AVAR at averaging factor m (1 <= m <= (N - 1)/2; 0 outside).
  double avar(std::uint64_t m) const;

  // Points at the given m. The edf (hence the interval) assumes `noise`, or,
  // with auto_noise, the power-law type nearest the local log-log slope of
  // the curve between the neighbouring points (-1 PM, -1/2 white FM,
  // 0 flicker FM, +1/2 RW FM; PM taken as white).
  std::vector<AllanPoint> evaluate(std::span<const std::uint64_t> ms, AllanNoise noise = AllanNoise::WhiteFM,
                                   bool auto_noise = true) const;

  // Octave-spaced m = 1, 2, 4, ... with m <= max_m and N - 2m + 1 >= min_terms.
  std::vector<std::uint64_t> octaves(std::uint64_t min_terms = 2) const;

 private:
  double tau0_ = 1.0;
  std::vector<double> x_;  // x_[k] = X_k (x_[0] = 0)
  std::uint64_t n_ = 0;
  double ref_ = 0.0;
  double sum_ = 0.0;
  double comp_ = 0.0;
};

// Direct O(N m) evaluation of the same estimator from the rate samples, for
// the tests (no cumulative sums, no compensation).
double allan_variance_direct(std::span<const double> y, std::uint64_t m);

// Analytic AVAR of sampled processes (rate samples at tau0, tau = m tau0).
//
// Every AVAR term is half the squared difference of two adjacent m-sample
// block means, so for a stationary y with block sums S1 = y_0 + ... + y_{m-1}
// and S2 = y_m + ... + y_{2m-1}:
//   AVAR(m) = E[(S2 - S1)^2] / (2 m^2) = (Var S - Cov(S1, S2)) / m^2.
//
// White noise of variance sigma^2: Var S = m sigma^2, Cov = 0, so
//   AVAR(m) = sigma^2 / m,  i.e. sigma_A(tau) = sigma / sqrt(tau f_s).
//
// First-order Gauss-Markov (exponentially correlated) samples, variance
// sigma^2 and correlation rho^|k| with rho = exp(-tau0 / T_c) (exactly what
// the exact discretisation b_{k+1} = rho b_k + sigma sqrt(1 - rho^2) z gives):
//   Var S       = sigma^2 [m + 2 sum_{k=1}^{m-1} (m - k) rho^k]
//               = sigma^2 [m + 2 rho (m (1 - rho) - (1 - rho^m)) / (1 - rho)^2]
//   Cov(S1, S2) = sigma^2 sum_{i=0}^{m-1} sum_{j=m}^{2m-1} rho^(j-i)
//               = sigma^2 [rho (1 - rho^m)/(1 - rho)] [(1 - rho^m)/(1 - rho)]
//   AVAR(m) = (sigma^2 / m^2) [m + (2 rho (m (1 - rho) - (1 - rho^m))
//                                    - rho (1 - rho^m)^2) / (1 - rho)^2].
// Checks: m = 1 gives sigma^2 (1 - rho) = E[(y_1 - y_0)^2] / 2. The
// continuous limit (tau0 -> 0 at fixed tau = m tau0: 1 - rho -> tau0/T_c,
// rho^m -> e^{-tau/T_c}, the lone m is O(1/tau0) against O(1/tau0^2)) is the
// familiar closed form of the exponentially correlated process
//   AVAR(tau) = sigma^2 (T_c/tau)^2 [2 tau/T_c - 3 + 4 e^{-tau/T_c} - e^{-2 tau/T_c}]
// (IEEE Std 952 Annex C), which rises as 2 sigma^2 tau / (3 T_c) for
// tau << T_c (a rate random walk of K^2 = 2 sigma^2 / T_c), peaks at
// tau = 1.89 T_c with sigma_A = 0.618 sigma, and falls as
// sigma sqrt(2 T_c / tau) (white, of density 2 sigma^2 T_c) for tau >> T_c.
double allan_variance_white(double sigma, std::uint64_t m);
double allan_variance_gauss_markov(double sigma, double tau0_s, double tc_s, std::uint64_t m);
double allan_variance_gauss_markov_continuous(double sigma, double tc_s, double tau_s);

// IEEE Std 1293 read-offs from a curve (each with the tau it was read at).
struct AllanReadout {
  // Velocity random walk N: the -1/2 slope line sigma = N / sqrt(tau) fitted
  // to the shortest-tau points whose local slope is within 0.1 of -1/2, read
  // at tau = 1 s [m/s^2 sqrt(s) = m/s/sqrt(s)].
  bool white_found = false;
  double vrw = 0.0;
  double white_tau_lo = 0.0, white_tau_hi = 0.0;  // the points the line was fitted to
  // A later -1/2 run (the fused output's quantum-limited long-tau white
  // noise), separated from the first by a point off the line: the same fit
  // (slope tolerance 0.2, the long-tau points having few degrees of
  // freedom), read at 1 s.
  bool long_white_found = false;
  double vrw_long = 0.0;
  double long_white_tau_lo = 0.0, long_white_tau_hi = 0.0;
  // Bias instability B = min sigma / 0.664 (the flicker floor
  // sigma = B sqrt(2 ln 2 / pi)). floor_found is false when the minimum is
  // at the longest tau evaluated (the curve still falls: B is an upper bound).
  bool floor_found = false;
  double adev_min = 0.0;
  double tau_min = 0.0;
  double bias_instability = 0.0;
  // Rate random walk K: the +1/2 line sigma = K sqrt(tau / 3) fitted to the
  // points after the minimum whose local slope is within 0.15 of +1/2, read
  // at tau = 3 s [m/s^2 / sqrt(s)].
  bool rrw_found = false;
  double rrw = 0.0;
  double rrw_tau_lo = 0.0, rrw_tau_hi = 0.0;
};

inline constexpr double kFlickerFloorFactor = 0.6642824702679600;  // sqrt(2 ln 2 / pi)

AllanReadout allan_readout(std::span<const AllanPoint> curve);

}  // namespace qfusion::sim
