#include "qfusion/core/counters.hpp"

namespace qfusion::core {

const char* to_string(hal::ShotDecision d) {
  switch (d) {
    case hal::ShotDecision::Accepted: return "accepted";
    case hal::ShotDecision::RejectedAmbiguous: return "ambiguous";
    case hal::ShotDecision::RejectedResidual: return "residual";
    case hal::ShotDecision::RejectedInnovation: return "innovation-gate";
    case hal::ShotDecision::RejectedLowSlope: return "low-slope";
    case hal::ShotDecision::RejectedPriorTooWide: return "prior-too-wide";
    case hal::ShotDecision::RejectedBadReadout: return "bad-readout";
    case hal::ShotDecision::RejectedNoClassical: return "no-classical";
    case hal::ShotDecision::RejectedInconsistent: return "inconsistent";
    case hal::ShotDecision::MissingReadout: return "missing-readout";
    case hal::ShotDecision::kCount: break;
  }
  return "unknown";
}

}  // namespace qfusion::core
