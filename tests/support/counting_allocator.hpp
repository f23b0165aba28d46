// Counting replacements of every allocation entry point of the program:
// all operator new / new[] forms (plain, nothrow, aligned, aligned nothrow)
// and, on glibc, the C allocator: malloc, calloc, realloc, reallocarray,
// posix_memalign, aligned_alloc, memalign, valloc, pvalloc.
// Link counting_allocator.cpp into ONE executable only: it replaces the
// allocator for the whole program.
//
// The C functions are defined in the executable, which interposes them for
// every library (glibc's own internal calls included). They forward to
// glibc's __libc_* entry points, or, under AddressSanitizer (which owns the
// heap and intercepts these names itself), to ASan's __interceptor_*
// functions, so ASan still sees and checks every block. Under ASan strdup and
// strndup are interposed too: ASan's versions allocate without calling
// malloc, glibc's call it.
#pragma once

#include <cstdint>

namespace qfusion::testsupport {

// The C allocation functions, counted one by one.
enum class CAlloc : int {
  Malloc,
  Calloc,
  Realloc,
  Reallocarray,
  PosixMemalign,
  AlignedAlloc,
  Memalign,
  Valloc,
  Pvalloc,
  Strdup,   // counted here under ASan only (elsewhere as the malloc it calls)
  Strndup,  // likewise
  kCount
};
const char* to_string(CAlloc f);

struct AllocCounts {
  std::uint64_t news = 0;     // operator new / new[] calls (all forms)
  std::uint64_t deletes = 0;  // operator delete / delete[] calls with a non-null pointer
  std::uint64_t mallocs = 0;  // C allocation calls, all functions (0 if not interposed)
  std::uint64_t by_function[static_cast<int>(CAlloc::kCount)] = {};
  std::uint64_t total() const { return news + mallocs; }
  std::uint64_t of(CAlloc f) const { return by_function[static_cast<int>(f)]; }
};

AllocCounts alloc_counts();
void reset_alloc_counts();
// True when the C allocation functions are interposed in this build (glibc).
bool malloc_counted();

}  // namespace qfusion::testsupport
