// One scenario run through core::Engine, side by side with a classical-only
// navigation (core::Nav1D on the raw a_c), scored against the truth.
//
// Error metric, per quantity (specific force a, velocity v, position p) and
// per checkpoint time t (relative to the run start):
//   rms(t)  = sqrt( mean of e_k^2 over the classical samples with 0 < t_k <= t )
//   at(t)   = e at the first classical sample at or after t
// with e = estimate - truth, for the classical-only solution and the fused
// engine output alike.
//
// Fringe scoring: the scenario knows, for every shot, the true (s, n) of the
// measured signal (the inverse candidate nearest the true a_eff, see
// ShotTruth). An accepted shot whose (branch, fringe) differs from it is a
// wrong fringe; a wrong fringe on the right branch is a full-cycle slip (its
// a_q is off by a whole number of fringe periods).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "qfusion/core/config.hpp"
#include "qfusion/core/counters.hpp"
#include "qfusion/core/filter_observer.hpp"
#include "qfusion/hal/events.hpp"
#include "qfusion/sim/faults.hpp"
#include "qfusion/sim/scenario.hpp"

namespace qfusion::sim {

enum Quantity : int { kAccel = 0, kVelocity = 1, kPosition = 2, kQuantities = 3 };

struct ErrorAtTime {
  double rms = 0.0;
  double at = 0.0;
  std::uint64_t samples = 0;
};

struct CheckpointErrors {
  double t_s = 0.0;
  bool reached = false;
  ErrorAtTime classical[kQuantities]{};
  ErrorAtTime fused[kQuantities]{};
};

// How one shot's decision compares with the truth.
struct ShotVerdict {
  bool has_truth = false;
  bool wrong = false;         // accepted with (s, n) != the truth's
  bool wrong_branch = false;  // ... and s differs
  bool slip = false;          // ... with the right s: a full-cycle slip
  std::int32_t dn = 0;        // chosen n - true n (on the reference channel)
  int ref_channel = 0;        // the channel the engine's (s, n) is compared on
  double a_error = 0.0;       // a_quantum - a_eff (accepted shots)
};

// ref_channel: the channel whose (s, n) the status reports. With one bit in
// channel_mask it is that channel; with both (weighted fusion) the engine
// reports the (s, n) of the channel with the smaller measurement variance
// (ties: channel 0), which the runner finds with the engine's own
// FringeResolver::measurement_variance. -1: the lowest channel in the mask.
ShotVerdict judge_shot(const hal::ShotStatus& st, const ShotTruth& truth, int ref_channel = -1);

struct FringeSummary {
  std::uint64_t shots = 0;
  std::uint64_t decisions[static_cast<int>(hal::ShotDecision::kCount)] = {};
  std::uint64_t accepted = 0;
  std::uint64_t wrong = 0;
  std::uint64_t wrong_branch = 0;
  std::uint64_t slips = 0;
  std::uint64_t no_truth = 0;            // statuses whose shot truth was not found
  double max_abs_a_error = 0.0;          // over accepted shots, |a_q - a_eff|
  double rms_a_error_right = 0.0;        // over accepted right-fringe shots
};

// Per-sample and per-shot records for observers (CSV writers, tests).
struct SampleRecord {
  const ClassicalTruth* truth = nullptr;
  double classical_v = 0.0;
  double classical_p = 0.0;
  const hal::FusedOutput* fused = nullptr;
};

struct ShotRecord {
  const hal::ShotStatus* status = nullptr;
  const ShotTruth* truth = nullptr;  // nullptr if not found
  ShotVerdict verdict{};
};

class RunObserver {
 public:
  virtual ~RunObserver() = default;
  virtual void on_sample(const SampleRecord&) {}
  virtual void on_shot(const ShotRecord&) {}
  // Called every few thousand events with the fraction of the run done.
  virtual void on_progress(double /*fraction*/) {}
};

// Per-run errors on a regular time grid, for Monte Carlo aggregation
// (montecarlo.hpp); the runner fills it with no virtual call per sample.
// Bin b (0-based) ends at t_b = (b + 1) * bin_ns after the run start and holds
//   at[b][f]:     the value at the first classical sample at or after t_b;
//   sum_sq[b][q]: the sum of e^2 over the samples after the previous bin's
//                 last sample up to and including that sample (so with a
//                 bin a multiple of the sample period: over (t_{b-1}, t_b]);
//   count[b]:     how many samples that is.
// Bins the run does not reach stay zero (count 0, reached false).
struct RunBins {
  enum AtField : int {
    kClassicalA, kClassicalV, kClassicalP,  // classical-only error (estimate - truth)
    kFusedA, kFusedV, kFusedP,              // fused error
    kAccelSigma,                            // FusedOutput::accel_sigma
    kBiasError,                             // FusedOutput::bias - true bias
    kAtFields
  };
  static constexpr int kSumFields = 6;      // classical a, v, p, fused a, v, p
  hal::TimeNs bin_ns = 1'000'000'000;
  std::size_t bins = 0;
  std::vector<double> at;                   // bins * kAtFields
  std::vector<double> sum_sq;               // bins * kSumFields
  std::vector<std::uint32_t> count;         // bins
  std::vector<std::uint8_t> reached;        // bins

  // Sizes for `n` bins of `width` ns and zeroes everything (no allocation
  // when the size does not grow).
  void reset(hal::TimeNs width, std::size_t n);
};

struct RunOptions {
  std::vector<double> checkpoints_s = {10.0, 100.0, 500.0, 1000.0};  // those beyond the run are skipped
  RunObserver* observer = nullptr;
  // false: the observer gets on_shot and on_progress but no on_sample.
  bool sample_callbacks = true;
  RunBins* bins = nullptr;  // filled when set (reset by the caller)
  // Set: the engine reports every bias-filter step to it (an offline smoother).
  core::FilterObserver* filter_observer = nullptr;
  // Non-empty: the engine reads the scenario through a FaultInjector with
  // these faults; both solutions see the delivered classical readings, and
  // everything is scored against the scenario's truth (faults change
  // readings, not the truth: a drifted fringe still has the true (s, n)).
  std::span<const FaultSpec> faults{};
};

struct RunResult {
  bool engine_configured = false;
  std::vector<CheckpointErrors> checkpoints;
  FringeSummary fringe{};
  core::EngineCounters counters{};
  std::uint64_t classical_samples = 0;
  std::uint64_t fused_outputs = 0;
  std::uint64_t fused_unmatched = 0;  // fused outputs whose classical truth was not found
  double final_bias_estimate = 0.0;
  double final_bias_truth = 0.0;
};

// Runs the whole scenario through an engine built from engine_cfg.
RunResult run_scenario(const ScenarioConfig& scenario, const core::EngineConfig& engine_cfg,
                       const RunOptions& options = {});
// The same on a scenario built by the caller (any truth profile); it must not
// have emitted any event yet.
RunResult run_scenario(Scenario& scenario, const core::EngineConfig& engine_cfg, const RunOptions& options = {});

}  // namespace qfusion::sim
