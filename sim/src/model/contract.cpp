#include "qfusion/sim/contract.hpp"

#include <cstdio>
#include <cstdlib>

namespace qfusion::sim {

void contract_violation(const char* what) noexcept {
  std::fprintf(stderr, "qfusion sim: %s\n", what);
  std::fflush(stderr);
  std::abort();
}

}  // namespace qfusion::sim
