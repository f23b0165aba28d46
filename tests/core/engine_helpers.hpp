// Helpers shared by the engine, determinism and allocation tests.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include "event_gen.hpp"
#include "fringe_ref.hpp"
#include "qfusion/core/config.hpp"
#include "qfusion/hal/events.hpp"
#include "qfusion/hal/interfaces.hpp"

namespace qfusion::testsupport {

// qfusion mode with the fringe (offset, contrast) and the classical scale
// factor known: the prior, R and the two-state filter whose numbers these
// tests derive by hand. The defaults estimate both (fringe_tracker.hpp, the
// scale-factor state); their tests are the trackers' own and the stress
// studies' (tests/sim/test_stress.cpp).
inline core::EngineConfig known_model_config() {
  core::EngineConfig c;
  c.filter.estimate_scale_factor = false;
  c.filter.scale_factor_sigma0 = 1e-12;  // no unmodelled scale factor in the prior
  c.fringe.estimate = false;
  return c;
}

// A clean stream matching EngineConfig's defaults (780 nm, T = 1 ms, 200 Hz,
// 1 Hz shots, N = 1e4): mid-fringe truth with a small oscillation, the
// paper's classical errors (sigma_c 1.4e-3, bias 2e-3 constant + 1e-3 GM)
// and the formula shot noise 1/(k_eff T^2 sqrt N) = 6.2e-4 on the acceleration.
inline GenConfig clean_gen(double duration_s, std::uint64_t seed) {
  GenConfig g;
  g.seed = seed;
  g.duration_s = duration_s;
  const double scale = gen_scale(g);
  const double period = kTwoPi / scale;
  g.a0 = 12.0 * period + 0.002;  // theta ~ 0.03 rad: mid-fringe
  g.amp = 0.005;
  g.freq_hz = 0.05;
  g.classical_sigma = 1.4e-3;
  g.bias_const = 2e-3;
  g.gm_sigma = 1e-3;
  g.gm_tau_s = 2000.0;
  g.quantum_accel_sigma = 1.0 / (scale * std::sqrt(g.atoms));
  return g;
}

// Insert extra events into a delivery-ordered stream after every event with
// a time <= theirs.
inline std::vector<hal::InputEvent> merged(std::vector<hal::InputEvent> base,
                                           const std::vector<hal::InputEvent>& extra) {
  for (const hal::InputEvent& e : extra) {
    const hal::TimeNs t = event_time(e);
    std::size_t i = 0;
    while (i < base.size() && event_time(base[i]) <= t) ++i;
    base.insert(base.begin() + static_cast<std::ptrdiff_t>(i), e);
  }
  return base;
}

inline bool all_finite(const hal::FusedOutput& o) {
  return std::isfinite(o.accel) && std::isfinite(o.accel_sigma) && std::isfinite(o.bias) &&
         std::isfinite(o.scale_factor) && std::isfinite(o.velocity) && std::isfinite(o.position);
}

inline bool all_finite(const hal::ShotStatus& s) {
  return std::isfinite(s.a_prior) && std::isfinite(s.a_prior_sigma) && std::isfinite(s.a_quantum) &&
         std::isfinite(s.a_quantum_sigma) && std::isfinite(s.p_wrong) && std::isfinite(s.innovation) &&
         std::isfinite(s.bias) && std::isfinite(s.bias_sigma) && std::isfinite(s.scale_factor);
}

}  // namespace qfusion::testsupport
