// The table of Monte Carlo studies: every row resolves by name into the
// preset make_study() builds, and an unknown name is refused with the list.
#include <catch2/catch.hpp>

#include <set>
#include <stdexcept>
#include <string>

#include "qfusion/sim/montecarlo.hpp"
#include "qfusion/sim/study_table.hpp"

using namespace qfusion;

TEST_CASE("every study of the table resolves by name into its preset, title and default runs", "[sim][studies]") {
  const auto table = sim::study_table();
  REQUIRE(!table.empty());
  REQUIRE(sim::study_names().size() == table.size());
  std::set<std::string> seen;
  for (std::size_t i = 0; i < table.size(); ++i) {
    const sim::StudyDefinition& row = table[i];
    CAPTURE(row.name);
    CHECK(seen.insert(row.name).second);             // names are unique
    CHECK(sim::study_names()[i] == row.name);        // study_names() is the table's order
    CHECK(sim::find_study(row.name) == &row);
    CHECK(std::string(row.title).size() > 10);
    const sim::StudyConfig st = sim::make_study(row.name, 3);
    CHECK(st.name == row.name);
    CHECK(st.title == row.title);
    CHECK(st.runs == row.default_runs);
    CHECK(st.seed == 3);
    CHECK(!st.cases.empty());
    std::set<std::string> cases;
    for (const sim::CaseConfig& c : st.cases) {
      CHECK(cases.insert(c.name).second);  // the CSV key is unique in a study
      CHECK(c.scenario.seed == 3);
      CHECK(c.scenario.duration_s == st.duration_s);
    }
  }
}

TEST_CASE("an unknown study name is refused with an error that lists every study", "[sim][studies]") {
  CHECK(sim::find_study("no-such-study") == nullptr);
  CHECK(sim::find_study("") == nullptr);
  CHECK(sim::find_study("figs6") == nullptr);  // no prefix match
  std::string what;
  try {
    (void)sim::make_study("no-such-study");
  } catch (const std::invalid_argument& e) {
    what = e.what();
  }
  CAPTURE(what);
  CHECK(what.find("unknown study 'no-such-study'") != std::string::npos);
  for (const std::string& n : sim::study_names()) CHECK(what.find(n) != std::string::npos);
}
