// Engine benchmarks on a converged engine fed the realistic default stream.
//
// Each benchmark replays the stream after a 300 s warm-up and times only the
// calls it is about, with manual timing (steady_clock around the stretch,
// minus the calibrated cost of the two clock reads). Everything else -- the
// other events, restarting from the warmed-up snapshot when the stream runs
// out -- happens outside the timed stretches.
//
// Counters in the output: target_ns (the budget, read by bench_table.py),
// batch (calls per iteration; the table divides by it), and diagnostics.
#include <benchmark/benchmark.h>

#include <array>
#include <cmath>
#include <memory>
#include <type_traits>

#include "bench_support.hpp"
#include "qfusion/core/engine.hpp"

namespace qfusion::bench {
namespace {

using Kind = hal::InputEvent::Kind;

static_assert(std::is_copy_constructible_v<core::Engine>,
              "the benchmarks restart from a copy of a warmed-up engine");

// A converged engine, a snapshot of it at the end of the warm-up, and the
// replay position in the stream.
class Replay {
 public:
  explicit Replay(const Stream& s) : stream_(s) {
    core::EngineConfig cfg{};
    cfg.classical.rate_hz = s.rate_hz;
    snapshot_ = std::make_unique<core::Engine>(cfg, sink);
    for (std::size_t i = 0; i < s.warmup_end; ++i) snapshot_->on_event(s.events[i]);
    rewind();
  }

  core::Engine& engine() { return *engine_; }
  const hal::InputEvent& at(std::size_t i) const { return stream_.events[i]; }
  std::size_t size() const { return stream_.events.size(); }
  const core::Engine& snapshot() const { return *snapshot_; }

  // Back to the end of the warm-up (the engine copy shares the sink).
  void rewind() {
    engine_ = std::make_unique<core::Engine>(*snapshot_);
    pos = stream_.warmup_end;
    ++rewinds;
  }
  void rewind_if_done() {
    if (pos >= size()) rewind();
  }

  NullSink sink;
  std::size_t pos = 0;
  std::uint64_t rewinds = 0;

 private:
  const Stream& stream_;
  std::unique_ptr<core::Engine> snapshot_;
  std::unique_ptr<core::Engine> engine_;
};

void add_converged_counters(benchmark::State& st, const Replay& r) {
  const auto& f = r.snapshot().filter();
  st.counters["warm_bias_sigma"] = std::sqrt(f.bias_variance());
  const auto& c = r.snapshot().counters();
  const auto total = static_cast<double>(c.shots_total());
  st.counters["warm_accepted"] =
      total > 0 ? static_cast<double>(c.shot_count(hal::ShotDecision::Accepted)) / total : 0.0;
}

// (a) Engine::on_classical per classical sample in steady state. An iteration
// is kBatch samples, timed in runs between the shot events (which are
// processed untimed). Each run is first copied to a small local buffer, as a
// driver hands over a sample it just received, so the timed loop does not
// measure streaming the pre-generated stream out of memory. The reported
// iteration time is for kBatch samples (counter batch; the table divides).
void engine_classical(benchmark::State& st, const Stream& stream) {
  constexpr std::size_t kBatch = 100;
  Replay r(stream);
  std::array<hal::ClassicalSample, kBatch> buf{};
  std::uint64_t shots_during_classical = 0;
  for (auto _ : st) {
    double elapsed = 0.0;
    std::size_t done = 0;
    while (done < kBatch) {
      r.rewind_if_done();
      while (r.pos < r.size() && r.at(r.pos).kind != Kind::Classical) {
        r.engine().on_event(r.at(r.pos));
        ++r.pos;
      }
      std::size_t n = 0;
      while (r.pos + n < r.size() && r.at(r.pos + n).kind == Kind::Classical && done + n < kBatch) {
        buf[n] = r.at(r.pos + n).classical;
        ++n;
      }
      if (n == 0) continue;
      core::Engine& e = r.engine();
      const std::uint64_t shots_before = r.sink.shots;
      const auto t0 = Timer::now();
      for (std::size_t i = 0; i < n; ++i) e.on_classical(buf[i]);
      const auto t1 = Timer::now();
      elapsed += Timer::seconds(t0, t1);
      shots_during_classical += r.sink.shots - shots_before;
      done += n;
      r.pos += n;
    }
    st.SetIterationTime(elapsed);
  }
  st.counters["batch"] = static_cast<double>(kBatch);
  st.counters["target_ns"] = 10.0;
  st.counters["shots_in_timed"] = static_cast<double>(shots_during_classical);
  st.counters["rewinds"] = static_cast<double>(r.rewinds);
  add_converged_counters(st, r);
}
void BM_EngineClassical(benchmark::State& st) { engine_classical(st, default_stream()); }
BENCHMARK(BM_EngineClassical)->Name("engine/on_classical")->UseManualTime();

// (a) at 4 kHz classical input: the cubic window and its fourth differences
// are per shot (20x fewer shots per sample than at 200 Hz), the per-sample
// work is the same O(1) push and output.
void BM_EngineClassical4k(benchmark::State& st) { engine_classical(st, stream_4khz()); }
BENCHMARK(BM_EngineClassical4k)->Name("engine/on_classical/4khz")->UseManualTime();

// (a') The same calls, each timed on its own, for the distribution per call:
// p50_ns, p90_ns, p99_ns, p999_ns and max_ns counters and a histogram
// (CallTimes). A single ~10 ns call is close to the clock's own read cost
// (subtracted, calibrated), so the median here is rougher than (a)'s batch
// mean; the tail is what this is for: a call that takes 10x the median shows
// up in p99 and max, not in a mean.
void engine_classical_per_call(benchmark::State& st, const Stream& stream, const char* name) {
  constexpr std::size_t kCalls = 200'000;  // per run; enough for a stable p99
  Replay r(stream);
  CallTimes times(kCalls);
  for (auto _ : st) {
    r.rewind_if_done();
    while (r.pos < r.size() && r.at(r.pos).kind != Kind::Classical) {
      r.engine().on_event(r.at(r.pos));
      ++r.pos;
      r.rewind_if_done();
    }
    const hal::ClassicalSample sample = r.at(r.pos).classical;
    core::Engine& e = r.engine();
    const auto t0 = Timer::now();
    e.on_classical(sample);
    const auto t1 = Timer::now();
    ++r.pos;
    const double dt = Timer::seconds(t0, t1);
    times.add_seconds(dt);
    st.SetIterationTime(dt);
  }
  times.report(st, name);  // no target: (a) holds the budget, this the distribution
}
void BM_EngineClassicalPerCall(benchmark::State& st) {
  engine_classical_per_call(st, default_stream(), "engine_on_classical_per_call");
}
BENCHMARK(BM_EngineClassicalPerCall)->Name("engine/on_classical/per_call")->UseManualTime()
    ->Iterations(200'000);
void BM_EngineClassicalPerCall4k(benchmark::State& st) {
  engine_classical_per_call(st, stream_4khz(), "engine_on_classical_per_call_4khz");
}
BENCHMARK(BM_EngineClassicalPerCall4k)->Name("engine/on_classical/per_call/4khz")->UseManualTime()
    ->Iterations(200'000);

// (b) The per-shot update: on_trigger plus the on_readout that pairs it,
// forms the window prediction, resolves the fringe and updates the filter.
// The classical samples in between are replayed untimed. An iteration is one
// shot; the readout must be processed inside on_readout (checked).
void engine_shot(benchmark::State& st, const Stream& stream, const char* name) {
  Replay r(stream);
  CallTimes times(20'000);
  for (auto _ : st) {
    r.rewind_if_done();
    while (r.at(r.pos).kind != Kind::Trigger) {
      r.engine().on_event(r.at(r.pos));
      ++r.pos;
      r.rewind_if_done();
    }
    const auto t0 = Timer::now();
    r.engine().on_trigger(r.at(r.pos).trigger);
    const auto t1 = Timer::now();
    ++r.pos;
    while (r.at(r.pos).kind != Kind::Readout) {  // the stream closes every shot
      r.engine().on_event(r.at(r.pos));
      ++r.pos;
    }
    const std::uint64_t shots_before = r.sink.shots;
    const auto t2 = Timer::now();
    r.engine().on_readout(r.at(r.pos).readout);
    const auto t3 = Timer::now();
    ++r.pos;
    if (r.sink.shots != shots_before + 1) {
      st.SkipWithError("the readout did not complete its shot inside on_readout");
      break;
    }
    const double dt = Timer::seconds(t0, t1) + Timer::seconds(t2, t3);
    times.add_seconds(dt);
    st.SetIterationTime(dt);
  }
  st.counters["target_ns"] = 250.0;
  times.report(st, name);
  st.counters["accepted"] = r.sink.shots > 0 ? static_cast<double>(r.sink.accepted) /
                                                   static_cast<double>(r.sink.shots)
                                             : 0.0;
  st.counters["rewinds"] = static_cast<double>(r.rewinds);
  add_converged_counters(st, r);
}
void BM_EngineShot(benchmark::State& st) { engine_shot(st, default_stream(), "engine_shot"); }
BENCHMARK(BM_EngineShot)->Name("engine/shot")->UseManualTime()->Iterations(20000);
// At 4 kHz the cubic window and the smoother's span hold 20x the samples.
void BM_EngineShot4k(benchmark::State& st) { engine_shot(st, stream_4khz(), "engine_shot_4khz"); }
BENCHMARK(BM_EngineShot4k)->Name("engine/shot/4khz")->UseManualTime()->Iterations(20000);

// Context, no target: the whole engine cost of one second of data (200
// classical samples, one trigger, one readout), from trigger to trigger.
void BM_EngineSecondOfData(benchmark::State& st) {
  Replay r(default_stream());
  for (auto _ : st) {
    r.rewind_if_done();
    while (r.at(r.pos).kind != Kind::Trigger) {
      r.engine().on_event(r.at(r.pos));
      ++r.pos;
      r.rewind_if_done();
    }
    std::size_t end = r.pos + 1;
    while (end < r.size() && r.at(end).kind != Kind::Trigger) ++end;
    core::Engine& e = r.engine();
    const auto t0 = Timer::now();
    for (std::size_t i = r.pos; i < end; ++i) e.on_event(r.at(i));
    const auto t1 = Timer::now();
    r.pos = end;
    st.SetIterationTime(Timer::seconds(t0, t1));
  }
  st.counters["rewinds"] = static_cast<double>(r.rewinds);
}
BENCHMARK(BM_EngineSecondOfData)->Name("engine/one_second_of_data")->UseManualTime()->Iterations(2000);

}  // namespace
}  // namespace qfusion::bench
