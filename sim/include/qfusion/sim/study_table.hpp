// The named Monte Carlo studies (docs/montecarlo-schema.md) as one table: a
// row per study with its name, its figure's title, its default number of
// runs and the function that adds its cases. make_study() and study_names()
// (montecarlo.hpp) read it; a new study is a new row.
#pragma once

#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "qfusion/sim/montecarlo.hpp"
#include "qfusion/sim/scenario.hpp"

namespace qfusion::sim {

struct StudyDefinition {
  const char* name;
  const char* title;           // the figure's title (StudyConfig::title, the JSON's "title")
  std::uint64_t default_runs;  // when make_study() is given runs = 0
  // Appends the study's cases, built on `base` (seed and duration set).
  void (*add_cases)(const ScenarioConfig& base, std::vector<CaseConfig>& cases);
};

// Every study, in the order they are documented.
std::span<const StudyDefinition> study_table();
// The row named `name`, or nullptr.
const StudyDefinition* find_study(std::string_view name);

}  // namespace qfusion::sim
