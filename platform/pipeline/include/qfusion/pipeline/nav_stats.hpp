// The navigation lines of qfusiond's stats file: sets sent, saturations per
// signal, and the navigation reset commands accepted and refused by reason.
#pragma once

#include <string>

#include "qfusion/pipeline/nav_output.hpp"
#include "qfusion/protocol/can_codec.hpp"

namespace qfusion::pipeline {

std::string nav_stats_text(const NavOutput& nav, const protocol::DecodeCounters& dc, std::uint64_t resets_applied);

}  // namespace qfusion::pipeline
