// qfusion-hil-check health: a health flag seen in the status sets, and recovery.
#include <cstdint>
#include <string>
#include <vector>

#include "hil_check.hpp"
#include "qfusion/protocol/can_codec.hpp"

namespace qfusion::hilcheck {

int health_check(const std::string& cfg_path, const std::string& cap_path, unsigned bit, int min_last_accepted) {
  qfusion::config::DaemonConfig cfg;
  if (!qfusion::config::load_config_file(cfg_path, cfg).ok) return 2;
  std::vector<proto::CandumpRecord> cap;
  if (!load_capture(cap_path, cap)) return 2;
  proto::StatusAssembler sa(cfg.can.ids);
  std::uint64_t sets = 0, with_flag = 0;
  std::vector<hal::ShotDecision> decisions;
  for (const auto& r : cap) {
    proto::StatusReadback sr;
    if (r.frame.id == cfg.can.ids.status && sa.push(r.frame, sr)) {
      sets++;
      if (sr.health_flags & (1u << bit)) with_flag++;
      decisions.push_back(sr.decision);
    }
  }
  check(with_flag > 0, "health bit " + std::to_string(bit) + " set in " + std::to_string(with_flag) + " of " +
                           std::to_string(sets) + " status sets");
  if (min_last_accepted > 0) {
    // Of the last N shots, N - 1 accepted and a refused one refused only by
    // the resolver's own rules: a host stall under emulation delivers a few
    // frames at once, their stamps make one window's prior honestly too wide
    // (seen in t50). Without recovery all N are refused.
    const int n = min_last_accepted;
    int accepted = 0, other = 0, seen = 0;
    for (auto it = decisions.rbegin(); it != decisions.rend() && seen < n; ++it, ++seen) {
      if (*it == hal::ShotDecision::Accepted) {
        accepted++;
      } else if (*it != hal::ShotDecision::RejectedAmbiguous && *it != hal::ShotDecision::RejectedPriorTooWide) {
        other++;
      }
    }
    check(seen == n && accepted >= n - 1 && other == 0,
          "recovered: " + std::to_string(accepted) + " of the last " + std::to_string(seen) + " shots accepted (>= " +
              std::to_string(n - 1) + "), " + std::to_string(other) + " refused for another reason than the prior");
  }
  return failures ? 1 : 0;
}

}  // namespace qfusion::hilcheck
