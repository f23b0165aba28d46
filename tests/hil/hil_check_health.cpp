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
  std::vector<bool> acc;
  for (const auto& r : cap) {
    proto::StatusReadback sr;
    if (r.frame.id == cfg.can.ids.status && sa.push(r.frame, sr)) {
      sets++;
      if (sr.health_flags & (1u << bit)) with_flag++;
      acc.push_back(sr.decision == hal::ShotDecision::Accepted);
    }
  }
  check(with_flag > 0, "health bit " + std::to_string(bit) + " set in " + std::to_string(with_flag) + " of " +
                           std::to_string(sets) + " status sets");
  if (min_last_accepted > 0) {
    int tail = 0;
    for (auto it = acc.rbegin(); it != acc.rend() && *it; ++it) tail++;
    check(tail >= min_last_accepted, "recovered: the last " + std::to_string(tail) + " shots accepted (>= " +
                                         std::to_string(min_last_accepted) + ")");
  }
  return failures ? 1 : 0;
}

}  // namespace qfusion::hilcheck
