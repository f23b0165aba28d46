// Allocation test: after construction the engine must not allocate, whatever
// the input (every fault reaction included). Built against
// qfusion_core_nomalloc (EIGEN_RUNTIME_NO_MALLOC, eigen_assert routed to
// tests/support/eigen_check, on with NDEBUG too) with the counting allocator
// of tests/support (every operator new form and the whole C allocator) in
// this executable only.
#include <catch2/catch.hpp>

#include <Eigen/Core>
#include <array>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "counting_allocator.hpp"
#include "eigen_check.hpp"
#include "engine_helpers.hpp"
#include "fault_script.hpp"
#include "qfusion/core/engine.hpp"
#include "recording_sink.hpp"

using namespace qfusion::core;
using namespace qfusion::testsupport;
namespace hal = qfusion::hal;
namespace eigen_check = qfusion::eigen_check;
using hal::ShotDecision;

namespace {

// Keeps the compiler from eliding allocation / free pairs in the self-tests.
void* volatile g_escape = nullptr;

// Eigen's check armed, the counters reset, eigen_assert failures recorded
// (not aborting) for the scope; read the counts before any Catch2 macro runs
// (Catch2 allocates).
class Measure {
 public:
  Measure() {
    eigen_check::reset();
    eigen_check::set_abort_on_failure(false);
    Eigen::internal::set_is_malloc_allowed(false);
    reset_alloc_counts();
  }
  void stop() {
    if (stopped_) return;
    counts = alloc_counts();
    eigen_failures = eigen_check::failures();
    Eigen::internal::set_is_malloc_allowed(true);
    eigen_check::set_abort_on_failure(true);
    stopped_ = true;
  }
  ~Measure() { stop(); }
  AllocCounts counts;
  std::uint64_t eigen_failures = 0;

 private:
  bool stopped_ = false;
};

std::string describe(const AllocCounts& c, std::uint64_t eigen_failures) {
  std::string s = std::to_string(c.news) + " operator new, " + std::to_string(c.mallocs) + " C allocations";
  for (int f = 0; f < static_cast<int>(CAlloc::kCount); ++f) {
    if (c.by_function[f] != 0) s += std::string(" (") + to_string(static_cast<CAlloc>(f)) + " " + std::to_string(c.by_function[f]) + ")";
  }
  return s + ", " + std::to_string(eigen_failures) + " eigen_assert failures";
}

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

// The reaction checks below are derived for a known fringe and no
// unmodelled scale factor; the defaults run the same script at the end.
EngineConfig config_for(Mode mode, int channels) {
  EngineConfig cfg = mode == Mode::Paper ? paper_config() : known_model_config();
  cfg.atom.channels = channels;
  cfg.filter.estimate_scale_factor = (channels == 2);
  cfg.classical.max_jump = kScriptMaxJump;
  cfg.classical.stuck_samples = kScriptStuckSamples;
  return cfg;
}

// Counts what the scripted run must show, without allocating.
class FlagSink : public hal::OutputSink {
 public:
  void on_fused(const hal::FusedOutput& o) override {
    ++fused;
    if (o.flags & hal::fused_flags::kNoQuantumAiding) ++no_aiding;
    if (!all_finite(o)) ++nonfinite;
  }
  void on_shot(const hal::ShotStatus& s) override {
    ++shots;
    if (!all_finite(s)) ++nonfinite;
  }
  std::uint64_t fused = 0, shots = 0, no_aiding = 0, nonfinite = 0;
};

struct ScriptRun {
  std::array<EngineCounters, kSegments + 1> at{};  // counters at each segment start, [kSegments]: the end
  std::array<FlagSink, kSegments + 1> sink_at{};
  AllocCounts counts;
  std::uint64_t eigen_failures = 0;
  EngineCounters delta(Segment s) const;
  std::uint64_t no_aiding(Segment s) const {
    const int i = static_cast<int>(s);
    return sink_at[static_cast<std::size_t>(i + 1)].no_aiding - sink_at[static_cast<std::size_t>(i)].no_aiding;
  }
};

EngineCounters ScriptRun::delta(Segment s) const {
  const auto i = static_cast<std::size_t>(s);
  const EngineCounters& a = at[i];
  const EngineCounters& b = at[i + 1];
  EngineCounters d;
  d.classical_held_nonfinite = b.classical_held_nonfinite - a.classical_held_nonfinite;
  d.classical_held_range = b.classical_held_range - a.classical_held_range;
  d.classical_held_spike = b.classical_held_spike - a.classical_held_spike;
  d.classical_held_stuck = b.classical_held_stuck - a.classical_held_stuck;
  d.classical_time_gaps = b.classical_time_gaps - a.classical_time_gaps;
  d.classical_steps = b.classical_steps - a.classical_steps;
  d.readouts_duplicate = b.readouts_duplicate - a.readouts_duplicate;
  d.readouts_late = b.readouts_late - a.readouts_late;
  d.fringe_reacquisitions = b.fringe_reacquisitions - a.fringe_reacquisitions;
  for (int k = 0; k < static_cast<int>(ShotDecision::kCount); ++k) d.shots[k] = b.shots[k] - a.shots[k];
  return d;
}

// Constructs the engine, then feeds the stream with everything counted.
void run_script(const EngineConfig& cfg, const ScriptedStream& st, ScriptRun& r) {
  FlagSink sink;
  Engine eng(cfg, sink);
  Measure m;
  for (int s = 0; s < kSegments; ++s) {
    r.at[static_cast<std::size_t>(s)] = eng.counters();
    r.sink_at[static_cast<std::size_t>(s)] = sink;
    for (std::size_t i = st.segment_begin[s]; i < st.segment_begin[s + 1]; ++i) eng.on_event(st.events[i]);
  }
  eng.flush();
  r.at[kSegments] = eng.counters();
  r.sink_at[kSegments] = sink;
  m.stop();
  r.counts = m.counts;
  r.eigen_failures = m.eigen_failures;
}

std::uint64_t refusals(const EngineCounters& d) {
  return d.shot_count(ShotDecision::RejectedResidual) + d.shot_count(ShotDecision::RejectedInnovation);
}

}  // namespace

TEST_CASE("the counting allocator counts every entry point (so the zeros below can fail)", "[alloc]") {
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
  CHECK(alloc_counts().mallocs == 0);  // operator new is counted once, not again as malloc

#if defined(__GLIBC__)
  REQUIRE(malloc_counted());
  // Every C entry point, called through volatile pointers (no elision), is
  // counted exactly once under its own name.
  void* (*volatile p_malloc)(std::size_t) = std::malloc;
  void* (*volatile p_calloc)(std::size_t, std::size_t) = std::calloc;
  void* (*volatile p_realloc)(void*, std::size_t) = std::realloc;
  void* (*volatile p_reallocarray)(void*, std::size_t, std::size_t) = reallocarray;
  int (*volatile p_posix_memalign)(void**, std::size_t, std::size_t) = posix_memalign;
  void* (*volatile p_aligned_alloc)(std::size_t, std::size_t) = std::aligned_alloc;
  void* (*volatile p_memalign)(std::size_t, std::size_t) = memalign;
  void* (*volatile p_valloc)(std::size_t) = valloc;
  void* (*volatile p_pvalloc)(std::size_t) = pvalloc;
  AllocCounts got[static_cast<int>(CAlloc::kCount)];
  bool nonnull[static_cast<int>(CAlloc::kCount)] = {};
  auto measure = [&](CAlloc f, void* p) {
    got[static_cast<int>(f)] = alloc_counts();
    nonnull[static_cast<int>(f)] = p != nullptr;
    g_escape = p;
    std::free(p);
  };
  reset_alloc_counts();
  measure(CAlloc::Malloc, p_malloc(24));
  reset_alloc_counts();
  measure(CAlloc::Calloc, p_calloc(3, 8));
  void* base = p_malloc(8);
  reset_alloc_counts();
  measure(CAlloc::Realloc, p_realloc(base, 4096));
  base = p_malloc(8);
  reset_alloc_counts();
  measure(CAlloc::Reallocarray, p_reallocarray(base, 64, 64));
  void* pm = nullptr;
  reset_alloc_counts();
  const int pm_rc = p_posix_memalign(&pm, 64, 100);
  measure(CAlloc::PosixMemalign, pm_rc == 0 ? pm : nullptr);
  reset_alloc_counts();
  measure(CAlloc::AlignedAlloc, p_aligned_alloc(64, 128));
  reset_alloc_counts();
  measure(CAlloc::Memalign, p_memalign(64, 100));
  reset_alloc_counts();
  measure(CAlloc::Valloc, p_valloc(100));
  reset_alloc_counts();
  measure(CAlloc::Pvalloc, p_pvalloc(100));
  for (CAlloc f : {CAlloc::Malloc, CAlloc::Calloc, CAlloc::Realloc, CAlloc::Reallocarray, CAlloc::PosixMemalign,
                   CAlloc::AlignedAlloc, CAlloc::Memalign, CAlloc::Valloc, CAlloc::Pvalloc}) {
    const AllocCounts& g = got[static_cast<int>(f)];
    INFO(to_string(f) << ": " << describe(g, 0));
    CHECK(nonnull[static_cast<int>(f)]);
    CHECK(g.of(f) == 1);
    CHECK(g.mallocs == 1);
    CHECK(g.news == 0);
  }
  // Functions that allocate inside the C library are seen too.
  const char* volatile text = "allocated";
  reset_alloc_counts();
  char* dup = strdup(text);
  const AllocCounts d = alloc_counts();
  g_escape = dup;
  std::free(dup);
  CHECK(d.mallocs >= 1);
#endif
}

TEST_CASE("eigen_assert is on in this build (NDEBUG or not) and reports a forbidden heap allocation",
          "[alloc]") {
#if defined(NDEBUG)
  INFO("built with NDEBUG");
#endif
  std::uint64_t fired = 0, news = 0, c_allocs = 0;
  eigen_check::Failure first;
  {
    Measure m;
    Eigen::MatrixXd dynamic(4, 4);  // a heap allocation inside Eigen
    dynamic.setZero();
    g_escape = dynamic.data();
    m.stop();
    fired = m.eigen_failures;
    first = eigen_check::first_failure();
    news = m.counts.news;
    c_allocs = m.counts.mallocs;
  }
  CHECK(fired == 1);
  CHECK(std::strstr(first.expr, "heap allocation is forbidden") != nullptr);
  CHECK(news + c_allocs == 1);  // and the counting allocator saw it
  // Allowed again: no report.
  eigen_check::reset();
  eigen_check::set_abort_on_failure(false);
  {
    Eigen::MatrixXd ok(3, 3);
    g_escape = ok.data();
  }
  eigen_check::set_abort_on_failure(true);
  CHECK(eigen_check::failures() == 0);
}

TEST_CASE("engine does not allocate in steady state, random faults included", "[alloc]") {
  for (int channels : {1, 2}) {
    GenConfig g = faulty(115.0, 301);
    g.channels = channels;
    const Generated gen = generate(g);
    REQUIRE(gen.events.size() > 20000);
    for (Mode mode : {Mode::QFusion, Mode::Paper}) {
      EngineConfig cfg = mode == Mode::Paper ? paper_config() : EngineConfig{};
      cfg.atom.channels = channels;
      cfg.filter.estimate_scale_factor = (channels == 2);
      REQUIRE(validate(cfg).ok);
      HashingSink sink;
      Engine eng(cfg, sink);
      Measure m;
      for (const hal::InputEvent& e : gen.events) eng.on_event(e);
      eng.flush();
      m.stop();
      INFO((mode == Mode::Paper ? "paper" : "qfusion") << ", channels " << channels << ": "
                                                       << describe(m.counts, m.eigen_failures));
      CHECK(m.counts.total() == 0);
      CHECK(m.eigen_failures == 0);
      CHECK(sink.fused_count > 22000);  // the engine did run
      CHECK(sink.shot_count > 100);
    }
  }
}

TEST_CASE("engine does not allocate at 4 kHz classical input, faults and evicted windows included", "[alloc][rate]") {
  // The cubic window, its fourth differences and the 4096-sample ring; the
  // second run's readouts come after their window left the ring.
  for (double latency : {0.05, 1.04}) {
    GenConfig g = faulty(25.0, 303);
    g.classical_rate_hz = 4000.0;
    g.readout_latency_s = latency;
    const Generated gen = generate(g);
    for (Mode mode : {Mode::QFusion, Mode::Paper}) {
      EngineConfig cfg = mode == Mode::Paper ? paper_config() : EngineConfig{};
      cfg.classical.rate_hz = 4000.0;
      cfg.classical.group_delay_s = 3e-4;
      cfg.timing.max_readout_latency_s = 2.0;
      cfg.timing.readout_timeout_s = 2.0;
      REQUIRE(validate(cfg).ok);
      HashingSink sink;
      Engine eng(cfg, sink);
      Measure m;
      for (const hal::InputEvent& e : gen.events) eng.on_event(e);
      eng.flush();
      m.stop();
      INFO((mode == Mode::Paper ? "paper" : "qfusion") << ", latency " << latency << ": "
                                                       << describe(m.counts, m.eigen_failures));
      CHECK(m.counts.total() == 0);
      CHECK(m.eigen_failures == 0);
      CHECK(sink.fused_count > 90000);  // the engine did run
      CHECK(sink.shot_count > 15);
      if (latency > 1.0) CHECK(eng.counters().shots_window_evicted > 5);
    }
  }
}

TEST_CASE("engine allocates nothing over a stream that drives every fault reaction", "[alloc][faults]") {
  for (int channels : {1, 2}) {
    GenConfig base = clean_gen(0.0, 11);
    base.channels = channels;
    base.amp = 0.3;  // the phase sweeps the fringe: contrast loss shows away from the zero crossing
    const ScriptedStream st = scripted_fault_stream(base);
    const ScriptedCounts& inj = st.injected;
    REQUIRE(inj.spikes > 0);
    REQUIRE(inj.stuck_flagged > 0);
    REQUIRE(inj.nonfinite > 0);
    REQUIRE(inj.range > 0);
    REQUIRE(inj.bus_off_triggers > 10);
    REQUIRE(inj.contrast_shots > 20);
    REQUIRE(inj.late_shots > 0);
    REQUIRE(inj.missing_shots > 0);
    REQUIRE(inj.duplicate_readouts > 0);
    REQUIRE(inj.beyond_shots > 0);
    for (Mode mode : {Mode::QFusion, Mode::Paper}) {
      const EngineConfig cfg = config_for(mode, channels);
      REQUIRE(validate(cfg).ok);
      auto run = std::make_unique<ScriptRun>();
      run_script(cfg, st, *run);
      const ScriptRun& r = *run;
      const bool qf = mode == Mode::QFusion;
      INFO((qf ? "qfusion" : "paper") << ", channels " << channels << ": " << describe(r.counts, r.eigen_failures));
      CHECK(r.counts.total() == 0);
      CHECK(r.eigen_failures == 0);
      CHECK(r.sink_at[kSegments].nonfinite == 0);

      // Each reaction fired, in its own segment, as often as it was provoked.
      using S = Segment;
      CHECK(r.delta(S::Spike).classical_held_spike == inj.spikes);
      CHECK(r.delta(S::Step).classical_steps == inj.steps);
      CHECK(r.delta(S::Stuck).classical_held_stuck == inj.stuck_flagged);
      CHECK(r.delta(S::NonFinite).classical_held_nonfinite == inj.nonfinite);
      CHECK(r.delta(S::Range).classical_held_range == inj.range);
      CHECK(r.delta(S::BusOff).classical_time_gaps == 1);
      CHECK(r.delta(S::BusOff).shot_count(ShotDecision::MissingReadout) == inj.bus_off_triggers);
      CHECK(r.no_aiding(S::BusOff) > 0);  // 12 s > timing.aiding_timeout_s
      CHECK(r.delta(S::Late).readouts_late == inj.late_readouts);
      CHECK(r.delta(S::Late).shot_count(ShotDecision::MissingReadout) == inj.late_shots);
      CHECK(r.delta(S::Missing).shot_count(ShotDecision::MissingReadout) == inj.missing_shots);
      CHECK(r.delta(S::Duplicate).readouts_duplicate == inj.duplicate_readouts);
      CHECK(r.delta(S::Beyond).shot_count(ShotDecision::RejectedBadReadout) == inj.beyond_shots);
      if (qf) {
        // A large step moves the bias by itself (one re-acquisition each);
        // a small one is refused, then found by the bias search.
        CHECK(r.delta(S::Step).fringe_reacquisitions >= inj.steps);
        CHECK(r.delta(S::SmallStep).classical_steps == 0);
        CHECK(refusals(r.delta(S::SmallStep)) >= 8);
        CHECK(r.delta(S::SmallStep).fringe_reacquisitions >= 2);
        // Loss of contrast: the residual check refuses the misplaced shots
        // (none in the clean warm-up). With C x 0.6 the nominal inverse
        // misplaces the phase by |theta - asin(0.6 sin theta)|, which is
        // within the 5-sigma residual (~0.08 rad) only for |theta| < ~0.2
        // rad: as the phase sweeps the fringe, ~85 % of the shots are refused.
        CHECK(r.delta(S::WarmUp).shot_count(ShotDecision::RejectedResidual) == 0);
        CHECK(r.delta(S::Contrast).shot_count(ShotDecision::RejectedResidual) >= inj.contrast_shots / 2);
      }
      // And the engine recovered: most shots of the clean tail accepted.
      CHECK(r.delta(S::Tail).shot_count(ShotDecision::Accepted) >= 20);
    }
    // The defaults (fringe tracking, scale-factor state, the prior's error
    // terms) over the same script: nothing allocated, nothing non-finite.
    EngineConfig dflt;
    dflt.atom.channels = channels;
    dflt.classical.max_jump = kScriptMaxJump;
    dflt.classical.stuck_samples = kScriptStuckSamples;
    REQUIRE(validate(dflt).ok);
    auto run = std::make_unique<ScriptRun>();
    run_script(dflt, st, *run);
    INFO("qfusion defaults, channels " << channels << ": " << describe(run->counts, run->eigen_failures));
    CHECK(run->counts.total() == 0);
    CHECK(run->eigen_failures == 0);
    CHECK(run->sink_at[kSegments].nonfinite == 0);
    CHECK(run->delta(Segment::Tail).shot_count(ShotDecision::Accepted) >= 20);
  }
}
