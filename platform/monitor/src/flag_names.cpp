#include "qfusion/monitor/flag_names.hpp"

namespace qfusion::monitor {

namespace {

// Bit i's name; the tables follow the bit order of hal::fused_flags and
// protocol::health_flags.
constexpr const char* kFusedNames[] = {"bias-converged", "no-quantum", "saturated", "gap",
                                       "held", "scale-est", "reacquiring", "suspect"};
constexpr const char* kHealthNames[] = {"can-warning", "can-passive", "bus-off", "can-restarted",
                                        "rx-overflow", "gpio-overflow", "decode-rejects", "clock-degraded",
                                        "rt-degraded", "log-overflow", "watchdog", "unconfigured"};

template <std::size_t N>
std::string names(std::uint16_t flags, const char* const (&table)[N]) {
  std::string out;
  for (unsigned i = 0; i < 16; ++i) {
    if ((flags & (1u << i)) == 0) continue;
    if (!out.empty()) out += ' ';
    out += i < N ? std::string(table[i]) : "bit" + std::to_string(i);
  }
  return out.empty() ? "-" : out;
}

}  // namespace

std::string fused_flag_names(std::uint16_t flags) { return names(flags, kFusedNames); }
std::string health_flag_names(std::uint16_t flags) { return names(flags, kHealthNames); }

}  // namespace qfusion::monitor
