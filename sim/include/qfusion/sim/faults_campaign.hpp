// Fault runs and the fault campaign (docs/faults.md).
//
// run_faulted() runs one scenario through a FaultInjector and core::Engine and
// scores it against the truth: fringe decisions (a wrong fringe is an accepted
// shot whose (s, n) is not the candidate nearest the true a_eff for the signal
// as delivered), non-finite outputs, the engine's counters, and the velocity
// error e(t) = v_fused - v_true on a 1 s grid.
//
// Recovery. Velocity is not observed by either sensor, so an error the fault
// put into v stays (it is reported as the final-error ratio). What the fault
// must not leave behind is a worse navigation: the growth of the velocity
// error over the last W = 10 s,
//   g(t) = e(t) - e(t - W),
// is compared with the envelope of the fault-free run of the same seed,
//   E = max over the run of |g_free(t)|.
// The recovery time is the smallest r >= 0 such that |g(t)| <= 2 E for every
// grid time t >= t_end + r (t_end: the fault's end; the onset for a step,
// which never ends); infinity when the last grid point still exceeds 2 E.
// Since g looks back W seconds, a fault that puts a jump into v recovers no
// sooner than W after its end.
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <span>
#include <string>
#include <vector>

#include "qfusion/core/config.hpp"
#include "qfusion/core/counters.hpp"
#include "qfusion/sim/faults.hpp"
#include "qfusion/sim/scenario.hpp"

namespace qfusion::sim {

struct FaultRunResult {
  bool configured = false;
  std::uint64_t shots = 0;
  std::uint64_t accepted = 0;
  std::uint64_t wrong = 0;        // accepted with the wrong (s, n): undetected wrong fringes
  std::uint64_t slips = 0;        // ... on the right branch: full-cycle slips
  std::uint64_t no_truth = 0;     // statuses with no shot truth (spurious triggers)
  std::uint64_t nonfinite = 0;    // fused outputs or statuses with a NaN/inf field
  std::uint64_t fused_outputs = 0;
  std::uint64_t injected = 0;     // events the faults touched
  core::EngineCounters counters{};
  std::vector<double> v_error;    // e(k s), k = 0 .. floor(D): the last output at or before k s
};

FaultRunResult run_faulted(const ScenarioConfig& scenario, const core::EngineConfig& engine,
                           std::span<const FaultSpec> faults);

// Counters that only move on an anomaly (the fault detections), summed.
std::uint64_t anomaly_count(const core::EngineCounters& c);
// Shots not accepted.
std::uint64_t rejected_count(const core::EngineCounters& c);

inline constexpr double kRecoveryWindowS = 10.0;  // W
inline constexpr double kNeverRecovered = std::numeric_limits<double>::infinity();

// E of a fault-free run (max |g|), and the recovery time of a faulted one.
double growth_envelope(const std::vector<double>& v_error);
double recovery_time(const std::vector<double>& v_error, double envelope, double t_end_s);

struct CampaignConfig {
  ScenarioConfig scenario{};          // seed replaced per run
  core::EngineConfig engine{};        // the engine built from scenario + this base
  // One row per entry; the faults of an entry run together (usually one).
  std::vector<std::vector<FaultSpec>> rows;
  std::vector<std::uint64_t> seeds;
  unsigned threads = 0;               // 0: hardware concurrency
};

struct CampaignRow {
  std::vector<FaultSpec> faults;      // the row's faults
  std::string name;                   // their names, joined by '+'
  bool transient = true;              // every fault of the row ends
  double t_start_s = 0.0;             // earliest fault start
  double t_end_s = 0.0;               // recovery is measured from here (latest end; a step's onset)
  std::uint64_t detections = 0;       // anomaly_count, faulted minus fault-free, summed over seeds
  std::uint64_t rejected = 0;         // rejected shots, faulted minus fault-free
  std::uint64_t wrong = 0;            // undetected wrong fringes
  std::uint64_t slips = 0;
  std::uint64_t nonfinite = 0;
  std::uint64_t shots = 0;
  std::uint64_t injected = 0;
  double peak_dv = 0.0;               // max over seeds of max |e(t)|, t >= fault start [m/s]
  double peak_ratio = 0.0;            // ... divided by the fault-free run's over the same span (max over seeds)
  double final_ratio = 0.0;           // |e(D)| / |e_free(D)|, max over seeds
  double recovery_s = 0.0;            // max over seeds (kNeverRecovered if any seed never recovers)
};

struct CampaignResult {
  std::vector<CampaignRow> rows;
  std::uint64_t shots = 0;            // faulted runs and fault-free runs
  std::uint64_t wrong = 0;            // over every run
  std::uint64_t free_wrong = 0;       // in the fault-free runs
  std::uint64_t nonfinite = 0;
  double worst_recovery_s = 0.0;      // over the transient faults
  double cpu_s = 0.0;                 // sum of per-run thread CPU time
};

// progress(done, total) is called from worker threads (serialised).
CampaignResult run_campaign(const CampaignConfig& cfg,
                            const std::function<void(std::size_t, std::size_t)>& progress = {});

// The default campaign: every fault kind with its default parameters, at t0,
// one row each.
std::vector<std::vector<FaultSpec>> default_campaign_rows(double t0_s);
// The engine configuration of the campaign: qfusion defaults with the
// classical spike test at 0.15 m/s^2 and the stuck test at 20 samples. The
// simulated truth (sigma_a = 1 m/s^2, f_c = 0.1 Hz) has a jerk of 0.6 m/s^3
// rms, so it moves < 0.01 m/s^2 per 5 ms sample and < 0.05 m/s^2 over the 5
// samples of the step test at 3 sigma; the white noise of a sample
// difference is 2e-3 m/s^2. 0.15 is also below half a fringe period
// (0.195 m/s^2), so no whole-fringe bias step passes unseen. White noise
// makes two identical readings a zero-probability event.
core::EngineConfig campaign_engine_base();

}  // namespace qfusion::sim
