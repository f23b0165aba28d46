// Short names of the fused flags and health flags bits (hal::fused_flags,
// protocol::health_flags), for the screen and the text snapshot.
#pragma once

#include <cstdint>
#include <string>

namespace qfusion::monitor {

// The set bits' names, space-separated; "-" when none is set; unknown bits as "bitN".
std::string fused_flag_names(std::uint16_t flags);
std::string health_flag_names(std::uint16_t flags);

}  // namespace qfusion::monitor
