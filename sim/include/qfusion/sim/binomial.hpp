// Exact binomial deviates for the atom projection noise.
//
// k ~ Binomial(n, p) with the portable generator of rng.hpp and the portable
// logarithm of core::dm, so the counts are reproducible across compilers and
// architectures. Two exact methods:
//   - n * min(p, 1-p) >= 10: Hormann's BTRS transformed rejection with
//     squeeze ("The generation of binomial random variates", J. Statist.
//     Comput. Simul. 46, 1993), whose acceptance test uses log-factorials;
//   - otherwise inversion by sequential search of the pmf from k = 0.
// p > 1/2 uses the symmetry k(n, p) = n - k(n, 1 - p).
#pragma once

#include <cstdint>

#include "qfusion/sim/rng.hpp"

namespace qfusion::sim {

// ln(k!): a table for k < 16, the Stirling series to 1/k^7 above (absolute
// error below 1e-14 at k = 16 and falling as k^-9).
double log_factorial(std::uint64_t k);

// One Binomial(n, p) deviate. p outside [0, 1] is clamped; NaN gives 0.
std::uint64_t binomial(Xoshiro256pp& rng, std::uint64_t n, double p);

// The two methods, exposed for the tests (both require 0 < p <= 1/2).
std::uint64_t binomial_inversion(Xoshiro256pp& rng, std::uint64_t n, double p);
std::uint64_t binomial_btrs(Xoshiro256pp& rng, std::uint64_t n, double p);

// n * p at or above which binomial() uses BTRS (for p <= 1/2).
inline constexpr double kBtrsMinMean = 10.0;

}  // namespace qfusion::sim
