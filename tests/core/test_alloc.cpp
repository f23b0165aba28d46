// Steady-state allocation test: after warm-up the engine must not allocate,
// whatever the input (faults included). Built against qfusion_core_nomalloc
// (EIGEN_RUNTIME_NO_MALLOC) with counting global operator new/delete
// (tests/support/counting_allocator.cpp) in this executable only.
#include <catch2/catch.hpp>

#include <Eigen/Core>
#include <cstdlib>
#include <memory>
#include <vector>

#include "counting_allocator.hpp"
#include "engine_helpers.hpp"
#include "qfusion/core/engine.hpp"
#include "recording_sink.hpp"

using namespace qfusion::core;
using namespace qfusion::testsupport;
namespace hal = qfusion::hal;

namespace {

// Keeps the compiler from eliding new/delete pairs in the self-test.
void* volatile g_escape = nullptr;

GenConfig faulty(double duration, std::uint64_t seed) {
  GenConfig g = clean_gen(duration, seed);
  g.amp = 0.3;
  g.faults.classical_nonfinite = 0.003;
  g.faults.classical_range = 0.003;
  g.faults.classical_backwards = 0.003;
  g.faults.classical_saturated = 0.003;
  g.faults.classical_seq_skip = 0.003;
  g.faults.trigger_glitch = 0.05;
  g.faults.trigger_backwards = 0.05;
  g.faults.readout_missing = 0.08;
  g.faults.readout_late = 0.05;
  g.faults.readout_duplicate = 0.05;
  g.faults.readout_no_trigger = 0.05;
  g.faults.readout_bad_channel = 0.05;
  g.faults.readout_bad_signal = 0.05;
  g.fault_guard_samples = 0;  // faults may hit shot windows too
  return g;
}

struct Measured {
  AllocCounts counts;
  std::uint64_t fused = 0, shots = 0;
};

// Feeds `steady` with Eigen's malloc check armed and the counters reset;
// reads the counters before any Catch2 macro runs (Catch2 allocates).
Measured run_steady(const EngineConfig& cfg, const std::vector<hal::InputEvent>& warm,
                    const std::vector<hal::InputEvent>& steady) {
  HashingSink sink;
  Engine eng(cfg, sink);
  for (const hal::InputEvent& e : warm) eng.on_event(e);
  Eigen::internal::set_is_malloc_allowed(false);
  reset_alloc_counts();
  for (const hal::InputEvent& e : steady) eng.on_event(e);
  eng.flush();
  const AllocCounts c = alloc_counts();
  Eigen::internal::set_is_malloc_allowed(true);
  Measured m;
  m.counts = c;
  m.fused = sink.fused_count;
  m.shots = sink.shot_count;
  return m;
}

std::vector<hal::InputEvent> after(const std::vector<hal::InputEvent>& ev, hal::TimeNs t, bool at_or_after) {
  std::vector<hal::InputEvent> out;
  for (const hal::InputEvent& e : ev) {
    const bool late = event_time(e) >= t;
    if (late == at_or_after) out.push_back(e);
  }
  return out;
}

}  // namespace

TEST_CASE("the counting allocator counts (so the zero below can fail)", "[alloc]") {
  reset_alloc_counts();
  {
    auto v = std::make_unique<std::vector<int>>(100);
    v->push_back(1);
    g_escape = v->data();
    g_escape = v.get();
  }
  const AllocCounts c = alloc_counts();
  CHECK(c.news >= 2);
  CHECK(c.deletes >= 2);
  if (malloc_counted()) {
    reset_alloc_counts();
    g_escape = std::malloc(64);
    const AllocCounts m = alloc_counts();
    std::free(g_escape);
    CHECK(m.mallocs == 1);
  }
  // aligned and nothrow forms are counted too
  reset_alloc_counts();
  struct alignas(64) Big {
    double d[8];
  };
  Big* big = new Big{};
  g_escape = big;
  delete big;
  int* ints = new (std::nothrow) int[3];
  g_escape = ints;
  delete[] ints;
  CHECK(alloc_counts().news == 2);
}

TEST_CASE("engine does not allocate in steady state, faults included", "[alloc]") {
  for (int channels : {1, 2}) {
    GenConfig g = faulty(115.0, 301);
    g.channels = channels;
    const Generated gen = generate(g);
    const hal::TimeNs split = g.t_start_ns + 15 * kNsPerS;
    // Warm-up 15 s, then 100 s with every kind of fault.
    const std::vector<hal::InputEvent> warm = after(gen.events, split, false);
    const std::vector<hal::InputEvent> steady = after(gen.events, split, true);
    REQUIRE(steady.size() > 20000);
    for (Mode mode : {Mode::QFusion, Mode::Paper}) {
      EngineConfig cfg = mode == Mode::Paper ? paper_config() : EngineConfig{};
      cfg.atom.channels = channels;
      cfg.filter.estimate_scale_factor = (channels == 2);
      REQUIRE(validate(cfg).ok);
      const Measured m = run_steady(cfg, warm, steady);
      INFO((mode == Mode::Paper ? "paper" : "qfusion") << ", channels " << channels << ": " << m.counts.news
                                                       << " operator new, " << m.counts.mallocs << " malloc");
      CHECK(m.counts.news == 0);
      CHECK(m.counts.mallocs == 0);
      CHECK(m.fused > 19000);  // the engine did run
      CHECK(m.shots > 80);
    }
  }
}
