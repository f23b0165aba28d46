// A broken precondition of the sim model library (sim/src/model): print what
// was broken and abort.
//
// The model library is what a backend links, and it is built without
// exceptions (sim/CMakeLists.txt), so it has no exception to throw. Its
// preconditions are caller bugs, not input errors: every program checks a
// user's scenario with validate() (scenario.hpp) before it builds one, and
// the truth profiles are only ever stepped forwards by Scenario. A violation
// therefore ends the program with the reason on stderr instead of running on
// with a wrong model.
#pragma once

namespace qfusion::sim {

// Prints "qfusion sim: <what>" to stderr and calls std::abort().
[[noreturn]] void contract_violation(const char* what) noexcept;

}  // namespace qfusion::sim
