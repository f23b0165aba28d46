// The value checks of a decoded checkpoint (checkpoint.cpp's decoder):
// finite numbers, PSD covariances, flags 0 or 1, magnitudes an engine
// reaches (docs/checkpoints.md). Internal to core.
#pragma once

#include "qfusion/core/checkpoint.hpp"

namespace qfusion::core {

// False for a snapshot no engine of its identity can produce.
bool checkpoint_values_ok(const EngineSnapshot& s);

}  // namespace qfusion::core
