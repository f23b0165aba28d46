// The static Allan-deviation study: a long run with zero true specific force
// (the paper's sensors, the truth profile at sigma_a = 0, so a(t) = 0
// exactly), through core::Engine by sim::run_scenario. The classical error
// a_c - a and the fused output error a_out - a of every 200 Hz sample are
// streamed into two AllanAccumulators (X at the base rate: 8 bytes per
// sample each), then evaluated at octave-spaced tau up to a quarter of the
// run.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "qfusion/core/config.hpp"
#include "qfusion/sim/allan.hpp"
#include "qfusion/sim/run.hpp"
#include "qfusion/sim/scenario.hpp"

namespace qfusion::sim {

struct AllanCurve {
  double mean = 0.0;              // mean error over the run [m/s^2]
  std::uint64_t samples = 0;
  std::vector<AllanPoint> points;
  AllanReadout readout{};
};

struct AllanStudyResult {
  double duration_s = 0.0;
  double tau0_s = 0.0;
  AllanCurve classical{};
  AllanCurve fused{};
  RunResult run{};                // the run's own scoring (checkpoints, fringes)
};

// scenario.truth.sigma_a is forced to 0; engine_base carries the method
// (core::paper_config() or core::EngineConfig{}). progress(fraction) is
// called now and then, if set.
AllanStudyResult run_allan_study(ScenarioConfig scenario, const core::EngineConfig& engine_base,
                                 const std::function<void(double)>& progress = {});

}  // namespace qfusion::sim
