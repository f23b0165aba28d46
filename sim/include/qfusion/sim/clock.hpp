// Virtual clock of the simulated backend: time moves only when told to.
#pragma once

#include "qfusion/hal/events.hpp"
#include "qfusion/hal/interfaces.hpp"

namespace qfusion::sim {

class VirtualClock final : public hal::Clock {
 public:
  explicit VirtualClock(hal::TimeNs start = 0) : now_(start) {}

  hal::TimeNs now() const override { return now_; }

  // Moves the clock forward to t; a time in the past leaves it where it is
  // (the clock is monotonic). Returns the clock's time afterwards.
  hal::TimeNs advance_to(hal::TimeNs t) {
    if (t > now_) now_ = t;
    return now_;
  }
  hal::TimeNs advance_by(hal::TimeNs dt) { return advance_to(now_ + (dt > 0 ? dt : 0)); }

  // Sets the clock unconditionally (a new run).
  void reset(hal::TimeNs t) { now_ = t; }

 private:
  hal::TimeNs now_ = 0;
};

}  // namespace qfusion::sim
