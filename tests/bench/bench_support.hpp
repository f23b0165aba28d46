// Shared pieces of the qfusion benchmarks: a realistic pre-generated event
// stream, a null sink the optimiser cannot see through, and a calibrated
// steady_clock for manual timing of short stretches of work.
#pragma once

#include <benchmark/benchmark.h>

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "qfusion/core/config.hpp"
#include "qfusion/hal/events.hpp"
#include "qfusion/hal/interfaces.hpp"

namespace qfusion::bench {

// Counts what the engine publishes and hands every record to DoNotOptimize.
class NullSink final : public hal::OutputSink {
 public:
  void on_fused(const hal::FusedOutput& out) override {
    benchmark::DoNotOptimize(out);
    ++fused;
  }
  void on_shot(const hal::ShotStatus& status) override {
    benchmark::DoNotOptimize(status);
    ++shots;
    if (status.decision == hal::ShotDecision::Accepted) ++accepted;
  }
  std::uint64_t fused = 0;
  std::uint64_t shots = 0;
  std::uint64_t accepted = 0;
};

// The scenario every engine benchmark replays: the default EngineConfig's
// sensor (200 Hz classical, 1 Hz shots, one interferometer, lambda = 780 nm,
// T = 1 ms, N = 10,000), a slowly varying acceleration of 2 +- 0.7 m/s^2
// (about 5 fringes from zero, swinging over 3.6 fringes), a 1e-3 m/s^2
// classical bias with a slow drift, classical white noise 1.4e-3 m/s^2 and
// shot noise 1/(k_eff T^2 sqrt N) on the atom acceleration. Triggers fall
// between classical samples; readouts arrive 50 ms after their trigger.
struct Stream {
  std::vector<hal::InputEvent> events;
  std::size_t warmup_end = 0;  // first event after the warm-up
  double warmup_s = 0.0;
  double measured_s = 0.0;
  double rate_hz = 200.0;  // classical rate (the engine is configured for it)
};

// Generated once per process (deterministic seed).
const Stream& default_stream();
// The same scenario with the classical sensor at 4 kHz (shorter).
const Stream& stream_4khz();

// steady_clock with its own read overhead measured, so a timed stretch can
// subtract the cost of the two clock reads around it.
class Timer {
 public:
  using Clock = std::chrono::steady_clock;
  static Clock::time_point now() { return Clock::now(); }
  // Seconds between a and b, minus the calibrated cost of one pair of reads
  // (never below zero).
  static double seconds(Clock::time_point a, Clock::time_point b);
  static double pair_overhead_s();
};

// Per-call times of one benchmark, for the tail: every timed call's duration
// is kept (storage reserved up front, outside the timed stretches) and
// reported as the counters p50_ns, p99_ns and max_ns. The mean per iteration
// that Google Benchmark reports hides a slow call in a thousand; these do not.
class CallTimes {
 public:
  explicit CallTimes(std::size_t capacity) { ns_.reserve(capacity); }
  // Drops samples beyond the capacity (never allocates while timing).
  void add_seconds(double s) {
    if (ns_.size() < ns_.capacity()) ns_.push_back(s * 1e9);
  }
  std::size_t size() const { return ns_.size(); }
  // Sets p50_ns, p90_ns, p99_ns, p999_ns, max_ns and calls_timed on st
  // (sorts the samples). With QFUSION_BENCH_HISTOGRAMS=DIR in the
  // environment it also writes DIR/<name>.csv: the per-call histogram, 8 bins
  // per octave (lower edge ns, upper edge ns, calls), empty bins left out.
  void report(benchmark::State& st, const char* name);

 private:
  void write_histogram(const char* name) const;
  std::vector<double> ns_;
};

}  // namespace qfusion::bench
