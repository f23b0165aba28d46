// The 1-sigma of the 1D navigation (Nav1D), propagated with it, one step per
// classical sample. The acceleration the navigation integrates has two error
// parts (engine_output.cpp): the bias and scale-factor estimate error, which
// changes only at shots (strongly correlated from sample to sample), and the
// classical white noise (independent per sample). Their contributions:
//   correlated part: no correlation model is assumed; the std of a sum is at
//     most the sum of the stds (Minkowski), so
//       sv_c += sa_c dt,   sp_c += sv_c dt + sa_c dt^2 / 2
//     bound the velocity / position error std whatever the correlation;
//   white part: exact covariance of (p, v) driven by white acceleration of
//     variance q per sample (G = [dt^2/2, dt]):
//       Ppp += 2 Ppv dt + Pvv dt^2 + q dt^4/4, Ppv += Pvv dt + q dt^3/2, Pvv += q dt^2.
// velocity_sigma = sv_c + sqrt(Pvv), position_sigma = sp_c + sqrt(Ppp): the
// std of the sum of the two parts is at most the sum of their stds.
// A position reset (a new origin at the current position) zeroes the position
// terms: the position relative to the new origin is exact at that instant;
// its correlation with the velocity error restarts at 0. Unknown (after a
// checkpoint restore, which does not carry this state): NaN until reset().
// Allocation-free, deterministic; the square roots only when read.
#pragma once

#include <limits>

#include "qfusion/core/dmath.hpp"
#include "qfusion/hal/events.hpp"

namespace qfusion::core {

class NavSigma {
 public:
  void reset() { *this = NavSigma{}; }
  // The state is not known (a restored navigation): NaN until reset().
  void set_unknown() {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    sv_c_ = sp_c_ = pvv_ = ppv_ = ppp_ = nan;
  }
  void reset_position() {
    sp_c_ = 0.0;
    ppp_ = 0.0;
    ppv_ = 0.0;
  }
  // One integration step of dt seconds with the correlated acceleration
  // std sa_c and the white acceleration variance q of this sample.
  void step(double dt, double sa_c, double q) {
    const double dt2 = dt * dt;
    sp_c_ += sv_c_ * dt + 0.5 * sa_c * dt2;
    sv_c_ += sa_c * dt;
    ppp_ += 2.0 * ppv_ * dt + pvv_ * dt2 + 0.25 * q * dt2 * dt2;
    ppv_ += pvv_ * dt + 0.5 * q * dt2 * dt;
    pvv_ += q * dt2;
  }
  double velocity_sigma() const { return sv_c_ + dm::sqrt(pvv_); }
  double position_sigma() const { return sp_c_ + dm::sqrt(ppp_); }

 private:
  double sv_c_ = 0.0;  // correlated part's velocity std bound
  double sp_c_ = 0.0;  // and position std bound
  double pvv_ = 0.0;   // white part's covariance of (p, v)
  double ppv_ = 0.0;
  double ppp_ = 0.0;
};

}  // namespace qfusion::core
