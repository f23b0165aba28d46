#include "qfusion/core/nav1d.hpp"

namespace qfusion::core {

void Nav1D::reset(double v0, double p0) {
  started_ = false;
  t_ = 0;
  a_ = 0.0;
  v_ = v0;
  p_ = p0;
}

void Nav1D::step(hal::TimeNs t, double accel) {
  if (started_) {
    const double dt = static_cast<double>(t - t_) * 1e-9;
    const double v_new = v_ + 0.5 * (a_ + accel) * dt;
    p_ += 0.5 * (v_ + v_new) * dt;
    v_ = v_new;
  }
  started_ = true;
  t_ = t;
  a_ = accel;
}

}  // namespace qfusion::core
