#include "qfusion/core/atom_model.hpp"

#include "qfusion/core/dmath.hpp"

namespace qfusion::core {

AtomModel::AtomModel(double wavelength_m, double half_interrogation_s, double phi0_rad,
                     double contrast, double offset)
    : k_eff_(4.0 * dm::kPi / wavelength_m),
      T_(half_interrogation_s),
      scale_(k_eff_ * half_interrogation_s * half_interrogation_s),
      period_(dm::kTwoPi / scale_),
      phi0_(phi0_rad),
      contrast_(contrast),
      offset_(offset) {}

double AtomModel::signal_from_phase(double phi) const { return offset_ + contrast_ * dm::sin(phi); }

double AtomModel::normalised(double signal) const {
  const double x = (signal - offset_) / contrast_;
  return x > 1.0 ? 1.0 : (x < -1.0 ? -1.0 : x);
}

double AtomModel::theta(double signal) const { return dm::asin(normalised(signal)); }

double AtomModel::accel(double theta, int branch, std::int32_t n) const {
  // branch +1: phi = theta + 2 pi n; branch -1: phi = pi - theta + 2 pi n.
  const double base = branch > 0 ? theta : dm::kPi - theta;
  return (base + dm::kTwoPi * static_cast<double>(n) - phi0_) / scale_;
}

double AtomModel::fringe_float(double a_prior, double theta, int branch) const {
  const double base = branch > 0 ? theta : dm::kPi - theta;
  return (scale_ * a_prior + phi0_ - base) / dm::kTwoPi;
}

FringeCandidate AtomModel::decompose_phase(double phi) {
  // Write phi = 2 pi n + r with r in [-pi/2, 3pi/2): r <= pi/2 is the rising
  // (s = +1) half of the fringe, theta = r; otherwise s = -1, theta = pi - r.
  const double n = dm::floor((phi + dm::kHalfPi) / dm::kTwoPi);
  const double r = phi - dm::kTwoPi * n;
  FringeCandidate c;
  c.n = static_cast<std::int32_t>(n);
  c.branch = r <= dm::kHalfPi ? std::int8_t{1} : std::int8_t{-1};
  c.accel = 0.0;
  return c;
}

}  // namespace qfusion::core
