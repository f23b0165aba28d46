// Eigen's assertions, on in every build of the allocation test.
//
// Force-included (-include) into every translation unit of
// qfusion_core_nomalloc and of the tests linked to it, before any Eigen
// header: eigen_assert, which carries the EIGEN_RUNTIME_NO_MALLOC check
// ("heap allocation is forbidden"), then no longer depends on assert() and
// stays on with -DNDEBUG. A failure goes to the handler below: by default it
// prints the assertion and aborts; a test may record failures instead and
// check the count.
#pragma once

#include <cstdint>

namespace qfusion::eigen_check {

struct Failure {
  const char* expr = "";
  const char* file = "";
  int line = 0;
};

// Called by eigen_assert on a false condition.
void failed(const char* expr, const char* file, int line) noexcept;

// Abort on a failure (the default), or count it and go on.
void set_abort_on_failure(bool abort_on_failure) noexcept;
std::uint64_t failures() noexcept;
Failure first_failure() noexcept;  // since the last reset
void reset() noexcept;

}  // namespace qfusion::eigen_check

#define eigen_assert(x) \
  ((x) ? static_cast<void>(0) : ::qfusion::eigen_check::failed(#x, __FILE__, __LINE__))
