// Monte Carlo campaigns over sim::run_scenario, and the named studies.
//
// A case is one scenario + engine configuration; a campaign runs it R times,
// run r with ScenarioConfig::run_index = r, so every random stream of the run
// is derive_seed(campaign seed, r, stream): a run's numbers depend only on
// (seed, r), never on the thread that ran it. Runs go to a pool of
// std::threads; each fills a per-run buffer (RunBins plus the consistency
// propagator's sigmas), and the buffers are added into the campaign totals
// strictly in run-index order, so every sum is bit-identical for any thread
// count. At most a fixed window of finished runs waits for its turn, so
// memory stays flat in R.
//
// What is aggregated, per time bin b (bin end t_b; see RunBins):
//   ms_at[f]   = (1/R) sum_r at_r[b][f]^2        (errors, accel_sigma, bias error)
//   ms_bin[q]  = sum_r sum_sq_r[b][q] / sum_r count_r[b]
//   ms_pred[k] = (1/R) sum_r sigma_r,k(t_b)^2    (velocity, position, bias)
// and the RMS is the square root. docs/montecarlo-schema.md names them in the
// JSON and CSV.
//
// The sigmas the filter's model predicts (ms_pred) come from the covariance
// propagator, an independent re-derivation of that model
// (covariance_propagator.hpp). The code: campaign.cpp runs and reduces,
// study_table.cpp holds the named studies (study_table.hpp),
// montecarlo_io.cpp writes the JSON and CSV.
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "qfusion/core/config.hpp"
#include "qfusion/hal/events.hpp"
#include "qfusion/sim/covariance_propagator.hpp"
#include "qfusion/sim/faults.hpp"
#include "qfusion/sim/profiles.hpp"
#include "qfusion/sim/run.hpp"
#include "qfusion/sim/scenario.hpp"

namespace qfusion::sim {

enum class ProfileKind : std::uint8_t { GaussMarkov, Vibration, Sled };

struct CaseConfig {
  std::string name;   // unique in a study (the CSV key)
  std::string label;  // for legends
  ScenarioConfig scenario{};     // seed = the campaign seed; run_index is set per run
  core::EngineConfig engine{};   // as passed to the engine (use engine_config())
  ProfileKind profile = ProfileKind::GaussMarkov;
  VibrationConfig vibration{};
  SledConfig sled{};
  // Injected into every run (empty: the scenario as it is). They change the
  // readings the engine gets, not the truth it is scored against.
  std::vector<FaultSpec> faults;
};

// Builds the scenario of run `run` of a case (its truth profile included).
std::unique_ptr<Scenario> make_scenario(const CaseConfig& c, std::uint64_t run);

struct CampaignOptions {
  std::uint64_t runs = 1000;
  unsigned threads = 0;          // 0: std::thread::hardware_concurrency()
  double bin_s = 1.0;
  std::vector<double> checkpoints_s = {10.0, 100.0, 500.0, 1000.0};
  bool predict = true;           // run the consistency propagator
  // Also smooth every run afterwards (qfusion/smoother/rts_smoother.hpp) and
  // aggregate its errors and sigmas (CampaignResult::sum_smooth_sq).
  bool smooth = false;
  // Called from the worker that reduced them, in run-index order, with the
  // run's own bins and the consistency propagator's variances at the bin
  // ends (pred[b * kPredFields + kPredVelocity] etc.; zeros with predict
  // off), for --keep-runs; must not throw.
  std::function<void(std::uint64_t run, const RunBins& bins, std::span<const double> pred)> on_run;
  // Called from the calling thread about 4 times a second and at the end.
  std::function<void(std::uint64_t done, std::uint64_t total)> on_progress;
};

// Per-bin smoothed fields (CampaignOptions::smooth): errors (estimate -
// truth) and the smoother's own sigma at the first sample at or after the
// bin end.
enum SmoothField : int {
  kSmoothVelocityError, kSmoothPositionError, kSmoothBiasError,
  kSmoothVelocitySigma, kSmoothPositionSigma, kSmoothBiasSigma,
  kSmoothFields
};

// Per-bin aggregate fields (ms_at).
inline constexpr int kAtFields = RunBins::kAtFields;
// kPredVelocity, kPredPosition, kPredBias (ms_pred): covariance_propagator.hpp.

struct FringeTotals {
  std::uint64_t shots = 0;
  std::uint64_t decisions[static_cast<int>(hal::ShotDecision::kCount)] = {};
  std::uint64_t accepted = 0;
  std::uint64_t rejected = 0;                 // every decision but accepted and missing-readout
  std::uint64_t undetected_wrong = 0;         // accepted with (s, n) != truth
  std::uint64_t undetected_slips = 0;         // ... right branch, wrong n
  std::uint64_t undetected_wrong_branch = 0;
  std::uint64_t detected_wrong = 0;           // rejected, and the best candidate was wrong
  std::uint64_t runs_with_undetected = 0;
  std::uint64_t no_truth = 0;
  double max_abs_a_error = 0.0;
  double sum_sq_a_error_right = 0.0;          // summed in run order
  std::uint64_t n_right = 0;
  double rms_a_error_right() const;
};

struct CampaignResult {
  std::uint64_t runs = 0;
  double bin_s = 1.0;
  std::size_t bins = 0;
  std::vector<double> t_s;                    // bin end times
  std::vector<std::uint64_t> reached;         // runs that reached each bin
  std::vector<double> sum_at_sq;              // bins * kAtFields: sum over runs of at^2
  std::vector<double> sum_bin_sq;             // bins * RunBins::kSumFields
  std::vector<std::uint64_t> bin_count;       // bins: samples over all runs
  std::vector<double> sum_pred_sq;            // bins * kPredFields
  bool smoothed = false;                      // CampaignOptions::smooth
  std::uint64_t smooth_failed = 0;            // runs the smoother refused (no accepted shot): left out
  std::vector<std::uint64_t> smooth_reached;  // bins: smoothed runs that reached each bin
  std::vector<double> sum_smooth_sq;          // bins * kSmoothFields: sum over smoothed runs of x^2
  FringeTotals fringes{};
  std::uint64_t classical_samples = 0;
  std::uint64_t fused_unmatched = 0;
  std::uint64_t engine_refused = 0;           // runs whose engine refused the configuration
  double wall_s = 0.0;                        // not deterministic

  // RMS over runs at bin b (0-based).
  double rms_at(std::size_t b, int field) const;
  double rms_bin(std::size_t b, int q) const;   // q: RunBins sum field
  double rms_pred(std::size_t b, int k) const;
  double rms_smooth(std::size_t b, int k) const;  // k: SmoothField
  // The bin whose end is t (nearest), or bins if none.
  std::size_t bin_at(double t) const;
};

// One run's own velocity sigma at bin b from on_run's pred (the square root
// of the propagated variance; 0 where there is none): what --keep-runs
// writes as fused_velocity_sigma.
double run_velocity_sigma(std::span<const double> pred, std::size_t b);

// Runs one case. Throws std::invalid_argument for a bad configuration.
CampaignResult run_campaign(const CaseConfig& c, const CampaignOptions& opt);

// ---------------------------------------------------------------------------
// Studies: named presets (docs/montecarlo-schema.md).

struct StudyConfig {
  std::string name;
  std::string title;
  std::uint64_t seed = 1;
  std::uint64_t runs = 1000;
  double duration_s = 1000.0;
  double bin_s = 1.0;
  std::vector<double> checkpoints_s = {10.0, 100.0, 500.0, 1000.0};
  std::vector<CaseConfig> cases;
};

// The study names, in the order they are documented.
const std::vector<std::string>& study_names();
// The preset `name` with the given overrides (runs/duration 0: the preset's
// default). Throws std::invalid_argument for an unknown name.
StudyConfig make_study(const std::string& name, std::uint64_t seed = 1, std::uint64_t runs = 0, double duration_s = 0.0);

// The classical rates a study can be run at (--classical-rate).
inline constexpr double kMinClassicalRateHz = 100.0;
inline constexpr double kMaxClassicalRateHz = 4000.0;

// Every case of the study with its classical sensor at rate_hz: the same
// physical sensor (set_classical_rate: white noise at constant density, the
// anti-aliasing cutoff a fraction of the rate) and the engine configuration
// following it (engine_config). Throws std::invalid_argument outside
// [kMinClassicalRateHz, kMaxClassicalRateHz] or when a case's sensor is not
// valid at that rate (e.g. a timestamp jitter above half the period).
void set_classical_rate(StudyConfig& st, double rate_hz);

struct StudyResult {
  StudyConfig config;
  std::vector<CampaignResult> cases;  // same order as config.cases
  unsigned threads = 0;
  double wall_s = 0.0;
};

// Runs every case of the study in order with opt's threads, predict and
// callbacks (runs, bin and checkpoints come from the study; on_progress
// counts runs over all cases; on_run gets (case index * runs + run)).
StudyResult run_study(const StudyConfig& st, const CampaignOptions& opt);

// The name of a case's profile for the JSON (the engine's enums are named
// in core/names.hpp).
const char* profile_str(ProfileKind p);

// The JSON document (schema qfusion.montecarlo v1). With run_info false the
// non-deterministic run_info object is left out (what the tests compare).
std::string study_json(const StudyResult& r, bool run_info = true, long peak_rss_kb = -1);
// The RMS-against-time CSV.
std::string study_csv(const StudyResult& r);

}  // namespace qfusion::sim
