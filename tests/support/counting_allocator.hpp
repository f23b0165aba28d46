// Counting replacements of the global allocation functions (all
// operator new / new[] forms: plain, nothrow, aligned, aligned nothrow).
// Link counting_allocator.cpp into ONE executable only: it replaces the
// allocator for the whole program.
//
// On glibc without a sanitizer it also interposes malloc / calloc / realloc
// (forwarding to __libc_*), so direct C allocations (e.g. Eigen's
// aligned_malloc, which does not go through operator new) are counted too.
// Under ASan the sanitizer owns malloc, so only operator new is counted;
// Eigen's own EIGEN_RUNTIME_NO_MALLOC check covers it where eigen_assert is on.
#pragma once

#include <cstdint>

namespace qfusion::testsupport {

struct AllocCounts {
  std::uint64_t news = 0;     // operator new / new[] calls (all forms)
  std::uint64_t deletes = 0;  // operator delete / delete[] calls with a non-null pointer
  std::uint64_t mallocs = 0;  // malloc / calloc / realloc calls (0 if not interposed)
  std::uint64_t total() const { return news + mallocs; }
};

AllocCounts alloc_counts();
void reset_alloc_counts();
// True when malloc / calloc / realloc are interposed in this build.
bool malloc_counted();

}  // namespace qfusion::testsupport
