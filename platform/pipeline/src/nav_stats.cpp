#include "qfusion/pipeline/nav_stats.hpp"

namespace qfusion::pipeline {

std::string nav_stats_text(const NavOutput& nav, const protocol::DecodeCounters& dc, std::uint64_t resets_applied) {
  const protocol::NavSaturations& s = nav.saturations();
  std::string o;
  auto line = [&o](const std::string& k, std::uint64_t v) { o += k + " " + std::to_string(v) + "\n"; };
  line("nav_every", nav.every());
  line("nav_sets_sent", nav.sets());
  line("nav_saturated_velocity", s.velocity);
  line("nav_saturated_position", s.position);
  line("nav_saturated_velocity_sigma", s.velocity_sigma);
  line("nav_saturated_position_sigma", s.position_sigma);
  line("nav_reset_accepted", dc.nav_reset_accepted);
  line("nav_reset_applied", resets_applied);
  line("nav_reset_refused_disabled", dc.nav_reset_disabled);
  for (int r = 1; r < protocol::kRejectCount; ++r) {
    if (static_cast<protocol::Reject>(r) == protocol::Reject::UnknownId) continue;  // never for this id
    line(std::string("nav_reset_refused_") + protocol::to_string(static_cast<protocol::Reject>(r)),
         dc.nav_reset_refused[r]);
  }
  return o;
}

}  // namespace qfusion::pipeline
