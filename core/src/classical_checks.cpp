#include "qfusion/core/classical_checks.hpp"

#include "qfusion/core/dmath.hpp"

namespace qfusion::core {

ClassicalChecks::ClassicalChecks(const ClassicalConfig& cfg) : cfg_(cfg) {
  jump_span_ns_ = static_cast<hal::TimeNs>(
      dm::round_half_away(static_cast<double>(kStepConfirm + 2) / cfg_.rate_hz * 1e9));
}

}  // namespace qfusion::core
