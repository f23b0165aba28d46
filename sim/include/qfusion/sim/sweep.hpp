// Parameter sweeps (qfusion-sim sweep, docs/montecarlo-schema.md): a grid of
// scenario keys, one Monte Carlo campaign per grid point, the RMS errors at
// chosen times per point.
//
// Every point runs the same run indices 0..R-1 with the same campaign seed:
// common random numbers, so the difference between two points is the effect
// of the parameter, not of different noise draws.
//
// Scale out: a shard K/N runs the contiguous block of points
// [floor(P K / N), floor(P (K + 1) / N)) and writes a shard file; merging the
// N shards gives the same bytes as the unsharded sweep, because both write
// the JSON and CSV from the same PointResults (the shard file keeps every
// number in its shortest round-trip form, so it reads back exactly).
#pragma once

#include <cstdint>
#include <initializer_list>
#include <string>
#include <string_view>
#include <vector>

#include "qfusion/sim/montecarlo.hpp"

namespace qfusion::sim {

struct SweepKey {
  std::string key;                  // dotted TOML key, e.g. engine.atom.half_interrogation_s
  std::vector<std::string> values;  // as given on the command line
};

// What a sweep is: everything its outputs depend on (not the thread count).
struct SweepPlan {
  std::string config;               // the scenario file as given
  std::string config_text;          // the file's TOML as parsed and re-serialised (fingerprinted)
  std::vector<SweepKey> keys;       // the first key varies slowest
  std::uint64_t runs = 100;
  double duration_s = 0.0;
  std::uint64_t seed = 1;
  double bin_s = 1.0;
  std::vector<double> at_s;         // report times (bin ends)

  std::size_t points() const;       // product of the value counts
  // The value index of each key at point p (row-major, last key fastest).
  std::vector<std::size_t> coords(std::size_t p) const;
  // 16 hex digits (FNV-1a 64) over a canonical text of the plan: shards of
  // different sweeps carry different fingerprints.
  std::string fingerprint() const;
};

// One report time of one point.
struct SweepAt {
  double t_s = 0.0;
  double velocity_rms = 0.0;            // fused, over the runs
  double position_rms = 0.0;
  double velocity_sigma = 0.0;          // the filter's own (covariance propagator)
  double position_sigma = 0.0;
  double classical_velocity_rms = 0.0;  // the classical sensor alone
  double classical_position_rms = 0.0;
};

struct PointResult {
  std::uint64_t index = 0;
  std::vector<SweepAt> at;              // plan.at_s order
  std::uint64_t shots = 0;
  std::uint64_t accepted = 0;
  std::uint64_t rejected = 0;
  std::uint64_t undetected_wrong = 0;
};

// Reduces a point's campaign to its report (at plan.at_s).
PointResult point_result(const SweepPlan& plan, std::uint64_t index, const CampaignResult& r);

// The points [first, last) of shard k of n over `points` (k < n).
struct ShardRange {
  std::uint64_t first = 0;
  std::uint64_t last = 0;
};
ShardRange shard_range(std::uint64_t items, std::uint64_t k, std::uint64_t n);

// The documents (schema qfusion.sweep v1); points must be in index order.
std::string sweep_json(const SweepPlan& plan, const std::vector<PointResult>& points);
std::string sweep_csv(const SweepPlan& plan, const std::vector<PointResult>& points);

// The pieces one after another (messages; GCC 12's -Wrestrict misfires on
// chains of std::string operator+).
inline std::string cat(std::initializer_list<std::string_view> parts) {
  std::string s;
  for (std::string_view p : parts) s.append(p.data(), p.size());
  return s;
}

// A value as JSON: a number if it reads as one, true/false, else a string.
bool sweep_value_number(const std::string& v, double& out);

}  // namespace qfusion::sim
