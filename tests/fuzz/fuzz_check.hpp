// Invariant checks for the fuzz targets: a violation prints what broke and
// traps, which libFuzzer reports as a crash and saves the input.
#pragma once

#include <cstdio>

#define QF_FUZZ_CHECK(cond, msg)                                                         \
  do {                                                                                   \
    if (!(cond)) {                                                                       \
      std::fprintf(stderr, "fuzz invariant violated at %s:%d: %s (%s)\n", __FILE__, __LINE__, \
                   msg, #cond);                                                          \
      __builtin_trap();                                                                  \
    }                                                                                    \
  } while (0)
