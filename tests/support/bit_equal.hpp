// Field-by-field bit equality of the engine's outputs (no memcmp over the
// structs' padding; -0.0 and 0.0 differ, NaN payloads count), for the
// determinism, checkpoint and replay tests.
#pragma once

#include <bit>
#include <cstdint>

#include "qfusion/hal/events.hpp"

namespace qfusion::testsupport {

inline bool same_bits(double a, double b) { return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b); }

inline bool same_bits(const hal::FusedOutput& a, const hal::FusedOutput& b) {
  return a.t == b.t && a.seq == b.seq && same_bits(a.accel, b.accel) && same_bits(a.accel_sigma, b.accel_sigma) &&
         same_bits(a.bias, b.bias) && same_bits(a.scale_factor, b.scale_factor) && same_bits(a.velocity, b.velocity) &&
         same_bits(a.position, b.position) && a.fringe == b.fringe && a.flags == b.flags;
}

inline bool same_bits(const hal::ShotStatus& a, const hal::ShotStatus& b) {
  return a.t_trigger == b.t_trigger && a.seq == b.seq && a.decision == b.decision &&
         a.channel_mask == b.channel_mask && a.branch == b.branch && a.fringe == b.fringe &&
         same_bits(a.a_prior, b.a_prior) && same_bits(a.a_prior_sigma, b.a_prior_sigma) &&
         same_bits(a.a_quantum, b.a_quantum) && same_bits(a.a_quantum_sigma, b.a_quantum_sigma) &&
         same_bits(a.p_wrong, b.p_wrong) && same_bits(a.margin, b.margin) && same_bits(a.innovation, b.innovation) &&
         same_bits(a.bias, b.bias) && same_bits(a.bias_sigma, b.bias_sigma) &&
         same_bits(a.scale_factor, b.scale_factor);
}

}  // namespace qfusion::testsupport
