// The spread of the shots' phases (phase_diversity.hpp).
#include "qfusion/core/phase_diversity.hpp"

#include "qfusion/core/dmath.hpp"

namespace qfusion::core {

void PhaseDiversity::add(double phase) {
  if (!dm::is_finite(phase)) return;
  const double alpha = 1.0 / static_cast<double>(n_ < kWindow ? n_ + 1 : kWindow);
  c_ += alpha * (dm::cos(phase) - c_);
  s_ += alpha * (dm::sin(phase) - s_);
  if (n_ < kWindow) ++n_;
}

double PhaseDiversity::concentration() const { return dm::sqrt(c_ * c_ + s_ * s_); }

bool PhaseDiversity::diverse() const { return n_ >= kMinShots && concentration() < kMaxConcentration; }

}  // namespace qfusion::core
