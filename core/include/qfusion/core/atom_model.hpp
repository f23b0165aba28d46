// Atom interferometer measurement model (paper eqs 2.1-2.2 and 3.1).
//
// Forward:  phi = k_eff a T^2 + phi0,   S/N = offset + C sin(phi).
// Inverse:  theta = asin(x), x = (S/N - offset) / C, and for branch s = +1
//           phi = theta + 2 pi n, for s = -1  phi = pi - theta + 2 pi n, so
//           a = (s theta + (2n + (1 - s)/2) pi - phi0) / (k_eff T^2).
// The paper's eq 3.1 adds phi0 where the forward model implies subtracting
// it; this inverse is the one consistent with the forward model.
#pragma once

#include <cstdint>

namespace qfusion::core {

struct FringeCandidate {
  double accel = 0.0;
  std::int8_t branch = 1;  // s
  std::int32_t n = 0;
};

class AtomModel {
 public:
  AtomModel() = default;
  AtomModel(double wavelength_m, double half_interrogation_s, double phi0_rad,
            double contrast, double offset);

  double k_eff() const { return k_eff_; }
  double scale() const { return scale_; }                 // k_eff T^2 [rad per m/s^2]
  double fringe_period() const { return period_; }        // 2 pi / scale [m/s^2]
  double phi0() const { return phi0_; }
  double contrast() const { return contrast_; }
  double offset() const { return offset_; }
  double half_interrogation() const { return T_; }
  // The fringe from an online estimate (fringe_tracker.hpp).
  void set_fringe(double offset, double contrast) {
    offset_ = offset;
    contrast_ = contrast;
  }

  double phase(double accel) const { return scale_ * accel + phi0_; }
  double signal_from_phase(double phi) const;             // offset + C sin(phi)
  double signal(double accel) const { return signal_from_phase(phase(accel)); }

  // Normalised fringe coordinate x = (S/N - offset)/C, clipped to [-1, 1].
  double normalised(double signal) const;
  double theta(double signal) const;                      // asin(normalised)

  double accel(double theta, int branch, std::int32_t n) const;

  // Real-valued fringe number for a branch that puts the candidate at a_prior;
  // rounding it gives the paper's n_hat_1 (s = +1) and n_hat_2 (s = -1), eq 3.3.
  double fringe_float(double a_prior, double theta, int branch) const;

  // The (s, n) whose candidate is the exact inverse of a noise-free phase phi.
  static FringeCandidate decompose_phase(double phi);

 private:
  double k_eff_ = 0.0;
  double T_ = 0.0;
  double scale_ = 0.0;
  double period_ = 0.0;
  double phi0_ = 0.0;
  double contrast_ = 1.0;
  double offset_ = 0.0;
};

}  // namespace qfusion::core
