// Helpers shared by the checkpoint tests (test_checkpoint.cpp,
// test_checkpoint_resume.cpp).
#pragma once

#include <cstdint>
#include <vector>

#include "bit_equal.hpp"
#include "engine_helpers.hpp"
#include "qfusion/core/checkpoint.hpp"
#include "qfusion/core/engine.hpp"
#include "recording_sink.hpp"

namespace qfusion::testsupport {

// Time stamps with white jitter (uniform, +-classical_us on the samples,
// +-trigger_us on the triggers, from a fixed LCG), so that the stamp-jitter
// estimators (prior_error.hpp) hold state that matters. The jitter is far
// below the 5 ms sample spacing and the 1.5 ms from a sample to a trigger,
// so the order of the events is kept.
inline std::vector<hal::InputEvent> jittered(std::vector<hal::InputEvent> ev, double classical_us, double trigger_us) {
  std::uint64_t r = 0x9E3779B97F4A7C15ull;
  const auto uniform = [&r]() {
    r = r * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<double>(r >> 11) * 0x1.0p-53 * 2.0 - 1.0;
  };
  for (hal::InputEvent& e : ev) {
    if (e.kind == hal::InputEvent::Kind::Classical) e.classical.t += static_cast<hal::TimeNs>(classical_us * 1e3 * uniform());
    if (e.kind == hal::InputEvent::Kind::Trigger) e.trigger.t += static_cast<hal::TimeNs>(trigger_us * 1e3 * uniform());
  }
  return ev;
}

inline core::EngineConfig sf_config() {
  core::EngineConfig cfg;
  cfg.filter.estimate_scale_factor = true;
  return cfg;
}

// A snapshot of a real engine after 60 s (so every field is non-trivial).
inline core::EngineSnapshot real_snapshot(const core::EngineConfig& cfg = sf_config()) {
  GenConfig g = clean_gen(60.0, 11);
  // A moving platform: the shots' phases spread over several fringes, so the
  // fringe estimate runs (phase_diversity.hpp).
  g.amp = 0.5;
  g.scale_factor = cfg.filter.estimate_scale_factor ? 3e-4 : 0.0;
  const Generated gen = generate(g);
  RecordingSink sink;
  core::Engine e(cfg, sink);
  for (const hal::InputEvent& ev : jittered(gen.events, 20.0, 20.0)) e.on_event(ev);
  core::EngineSnapshot s;
  e.snapshot(s);
  s.wall_ns = 1'765'000'000'123'456'789;
  s.sequence = 42;
  return s;
}

template <class T>
std::size_t mismatches(const std::vector<T>& a, std::size_t from, const std::vector<T>& b) {
  if (a.size() - from != b.size()) return static_cast<std::size_t>(-1);
  std::size_t n = 0;
  for (std::size_t i = 0; i < b.size(); ++i) n += same_bits(a[from + i], b[i]) ? 0 : 1;
  return n;
}

}  // namespace qfusion::testsupport
