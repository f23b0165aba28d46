// Datasheet terms -> model parameters; the conventions are in the header.
#include "qfusion/config/datasheet_units.hpp"

#include <cmath>

namespace qfusion::config::units {

double ug_to_m_s2(double ug) { return ug * 1e-6 * kStandardGravity; }
double m_s2_to_ug(double a) { return a / (1e-6 * kStandardGravity); }
double ppm_to_fraction(double ppm) { return ppm * 1e-6; }

double white_sigma_from_density(double d, double rate_hz) { return d * std::sqrt(rate_hz / 2.0); }
double white_sigma_from_vrw(double n, double rate_hz) {
  return n / std::sqrt(kSecondsPerHour) * std::sqrt(rate_hz);
}
double density_from_white_sigma(double sigma, double rate_hz) { return sigma / std::sqrt(rate_hz / 2.0); }
double vrw_from_white_sigma(double sigma, double rate_hz) {
  return sigma / std::sqrt(rate_hz) * std::sqrt(kSecondsPerHour);
}

double gm_sigma_from_bias_instability(double bi) { return bi / kGmAllanPeak; }

double gm_allan_deviation(double sigma, double tau_c, double tau) {
  // Allan variance of R(u) = sigma^2 exp(-|u| / tau_c): var of one tau-average
  // minus the covariance of two adjacent ones (docs/scenarios.md).
  const double x = tau / tau_c;
  const double v = (2.0 * x - 3.0 + 4.0 * std::exp(-x) - std::exp(-2.0 * x)) / (x * x);
  return sigma * std::sqrt(v);
}

double shot_sigma_from_sensitivity(double k, double shot_period_s) { return k / std::sqrt(shot_period_s); }

}  // namespace qfusion::config::units
