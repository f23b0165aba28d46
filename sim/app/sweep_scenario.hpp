// The grid points of a sweep as simulator cases: the scenario file (TOML,
// qfusiond's parser and names) with the swept keys set, read through
// config::parse_config and made a case as `run --config` makes it
// (scenario_file.hpp: the truth profile, true errors, the filter's model).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "qfusion/sim/montecarlo.hpp"
#include "qfusion/sim/sweep.hpp"

namespace qfusion::sim::app {

class SweepScenario {
 public:
  // Reads the file; `overrides` ("sim.duration_s=600", ...) are set before
  // the grid. False with a message on an unreadable or invalid file.
  bool load(const std::string& path, const std::vector<std::string>& overrides, std::string& error);
  // The base file's TOML as re-serialised (what the fingerprint covers).
  std::string text() const;
  // The case of grid point p of `plan`; false with the parser's message
  // (prefixed by the point's KEY=VALUE settings) when it refuses them.
  bool make_case(const SweepPlan& plan, std::size_t p, CaseConfig& out, std::string& error) const;
  // The scenario's duration and seed from the base file.
  double duration_s() const { return duration_s_; }
  std::uint64_t seed() const { return seed_; }

 private:
  struct Impl;
  std::shared_ptr<const Impl> impl_;
  std::string path_;
  double duration_s_ = 0.0;
  std::uint64_t seed_ = 1;
};

}  // namespace qfusion::sim::app
