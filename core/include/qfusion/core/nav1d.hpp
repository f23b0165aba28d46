// 1D navigation: velocity and position by trapezoidal integration.
#pragma once

#include "qfusion/hal/events.hpp"

namespace qfusion::core {

class Nav1D {
 public:
  void reset(double v0 = 0.0, double p0 = 0.0);
  // Integrates from the previous call; the first call only sets the start.
  void step(hal::TimeNs t, double accel);

  double velocity() const { return v_; }
  double position() const { return p_; }
  bool started() const { return started_; }

 private:
  bool started_ = false;
  hal::TimeNs t_ = 0;
  double a_ = 0.0;
  double v_ = 0.0;
  double p_ = 0.0;
};

}  // namespace qfusion::core
