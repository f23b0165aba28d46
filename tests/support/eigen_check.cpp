// The eigen_assert handler of the allocation-test build (eigen_check.hpp).
#include "eigen_check.hpp"

#include <atomic>
#include <cstdio>
#include <cstdlib>

namespace qfusion::eigen_check {
namespace {
std::atomic<bool> g_abort{true};
std::atomic<std::uint64_t> g_failures{0};
Failure g_first{};  // written by the first failure after a reset only
}  // namespace

void failed(const char* expr, const char* file, int line) noexcept {
  if (g_failures.fetch_add(1) == 0) g_first = Failure{expr, file, line};
  if (g_abort.load()) {
    std::fprintf(stderr, "%s:%d: eigen_assert failed: %s\n", file, line, expr);
    std::abort();
  }
}

void set_abort_on_failure(bool abort_on_failure) noexcept { g_abort.store(abort_on_failure); }
std::uint64_t failures() noexcept { return g_failures.load(); }
Failure first_failure() noexcept { return g_first; }
void reset() noexcept {
  g_failures.store(0);
  g_first = Failure{};
}

}  // namespace qfusion::eigen_check
