// 1D navigation: velocity and position by trapezoidal integration.
#pragma once

#include "qfusion/hal/events.hpp"

namespace qfusion::core {

class Nav1D {
 public:
  void reset(double v0 = 0.0, double p0 = 0.0);
  // Integrates from the previous call; the first call only sets the start.
  // (Inline: it runs twice per classical sample in the simulator.)
  void step(hal::TimeNs t, double accel) {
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

  // A new origin: the position becomes 0, the rest of the state stays.
  void reset_position() { p_ = 0.0; }

  double velocity() const { return v_; }
  double position() const { return p_; }
  bool started() const { return started_; }
  hal::TimeNs last_t() const { return t_; }
  double last_accel() const { return a_; }
  // Checkpoint restore: the exact integrator state of another instance.
  void set_state(bool started, hal::TimeNs t, double a, double v, double p) {
    started_ = started;
    t_ = t;
    a_ = a;
    v_ = v;
    p_ = p;
  }

 private:
  bool started_ = false;
  hal::TimeNs t_ = 0;
  double a_ = 0.0;
  double v_ = 0.0;
  double p_ = 0.0;
};

}  // namespace qfusion::core
