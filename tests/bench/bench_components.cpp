// Component benchmarks: the pieces of a shot update and the deterministic
// elementary functions against libm. Inputs are pre-generated (a power-of-two
// table cycled by index) so the loop measures the call, not the generator;
// calls are independent, so these are throughput figures.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstddef>
#include <random>
#include <vector>

#include "qfusion/core/atom_model.hpp"
#include "qfusion/core/bias_filter.hpp"
#include "qfusion/core/classical_window.hpp"
#include "qfusion/core/config.hpp"
#include "qfusion/core/dmath.hpp"
#include "qfusion/core/fringe_resolver.hpp"

namespace qfusion::bench {
namespace {

constexpr std::size_t kTable = 1024;  // power of two
constexpr std::size_t kMask = kTable - 1;

std::vector<double> uniform_table(double lo, double hi, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(lo, hi);
  std::vector<double> v(kTable);
  for (auto& x : v) x = u(rng);
  return v;
}

core::AtomModel default_model() {
  const core::EngineConfig cfg{};
  return core::AtomModel(cfg.atom.wavelength_m, cfg.atom.half_interrogation_s,
                         cfg.atom.phi0_rad[0], cfg.atom.contrast, cfg.atom.offset);
}

// FringeResolver::resolve in QFusion mode on realistic shots: true
// acceleration in [-5, 5] m/s^2, prior = truth + classical noise 1.4e-3,
// signal from the truth plus shot noise.
void BM_Resolve(benchmark::State& st) {
  const core::EngineConfig cfg{};
  const core::AtomModel model = default_model();
  const core::FringeResolver resolver(model, core::Mode::QFusion, cfg.quantum, cfg.resolver,
                                      cfg.atom.atoms_nominal);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> accel(-5.0, 5.0);
  std::normal_distribution<double> unit(0.0, 1.0);
  const double sigma_c = cfg.classical.white_sigma;
  const double sigma_q = 1.0 / (model.scale() * std::sqrt(cfg.atom.atoms_nominal));
  struct Shot {
    double signal, a_prior;
  };
  std::vector<Shot> shots(kTable);
  for (auto& s : shots) {
    const double a = accel(rng);
    s.signal = std::sin(model.phase(a + sigma_q * unit(rng)));
    s.a_prior = a + sigma_c * unit(rng);
  }
  const double prior_var = sigma_c * sigma_c;
  std::size_t i = 0;
  for (auto _ : st) {
    const Shot& s = shots[i];
    core::Resolution res = resolver.resolve(s.signal, cfg.atom.atoms_nominal, s.a_prior, prior_var);
    benchmark::DoNotOptimize(res);
    i = (i + 1) & kMask;
  }
}
BENCHMARK(BM_Resolve)->Name("resolver/resolve");

// BiasFilter::predict(1 s) + update at the atom rate, in steady state.
void BM_FilterPredictUpdate(benchmark::State& st) {
  core::FilterConfig fc{};
  fc.estimate_scale_factor = st.range(0) != 0;
  core::BiasFilter filter(fc);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> unit(0.0, 1.0);
  std::vector<double> z(kTable), a_ref(kTable);
  for (std::size_t k = 0; k < kTable; ++k) {
    z[k] = 1e-3 + 1.5e-3 * unit(rng);
    a_ref[k] = 2.0 + 0.5 * unit(rng);
  }
  const double r = 1.5e-3 * 1.5e-3;
  for (std::size_t k = 0; k < 4 * kTable; ++k) {  // converge first
    filter.predict(1.0);
    filter.update(z[k & kMask], a_ref[k & kMask], r, fc.innovation_gate_sigma);
  }
  std::size_t i = 0;
  for (auto _ : st) {
    filter.predict(1.0);
    core::BiasFilter::Update u = filter.update(z[i], a_ref[i], r, fc.innovation_gate_sigma);
    benchmark::DoNotOptimize(u);
    i = (i + 1) & kMask;
  }
  benchmark::DoNotOptimize(filter.state());
}
BENCHMARK(BM_FilterPredictUpdate)->Name("filter/predict_update")->ArgName("scale_factor")->Arg(0)->Arg(1);

// ClassicalRing::predict_window on a full ring of 200 Hz samples, for shot
// windows ending 50-55 ms before the newest sample (a typical readout latency).
void BM_PredictWindow(benchmark::State& st) {
  core::ClassicalRing ring;
  constexpr hal::TimeNs kDt = 5'000'000;
  std::mt19937_64 rng(13);
  std::normal_distribution<double> unit(0.0, 1.0);
  for (std::size_t k = 0; k < core::ClassicalRing::kCapacity; ++k) {
    ring.push({static_cast<hal::TimeNs>(k) * kDt + 1'000'000'000, 2.0 + 1.4e-3 * unit(rng), true});
  }
  const hal::TimeNs newest = ring.newest().t;
  std::uniform_int_distribution<hal::TimeNs> jitter(0, kDt);
  std::vector<hal::TimeNs> t0(kTable);
  for (auto& t : t0) t = newest - 50'000'000 - jitter(rng);
  constexpr hal::TimeNs kTwoT = 2'000'000;
  constexpr hal::TimeNs kMaxGap = 100'000'000;
  std::size_t i = 0;
  for (auto _ : st) {
    core::WindowPrediction p = ring.predict_window(t0[i], kTwoT, kMaxGap);
    benchmark::DoNotOptimize(p);
    i = (i + 1) & kMask;
  }
}
BENCHMARK(BM_PredictWindow)->Name("ring/predict_window");

// The same at 4 kHz with the cubic order (once per shot in qfusion mode at
// 1 kHz and up): 9 segments of 4-point stencils, windows ending 50-50.25 ms
// before the newest sample.
void BM_PredictWindowCubic4k(benchmark::State& st) {
  core::ClassicalRing ring;
  constexpr hal::TimeNs kDt = 250'000;
  std::mt19937_64 rng(14);
  std::normal_distribution<double> unit(0.0, 1.0);
  for (std::size_t k = 0; k < core::ClassicalRing::kCapacity; ++k) {
    ring.push({static_cast<hal::TimeNs>(k) * kDt + 1'000'000'000, 2.0 + 1.4e-3 * unit(rng), true});
  }
  const hal::TimeNs newest = ring.newest().t;
  std::uniform_int_distribution<hal::TimeNs> jitter(0, kDt);
  std::vector<hal::TimeNs> t0(kTable);
  for (auto& t : t0) t = newest - 50'000'000 - jitter(rng);
  constexpr hal::TimeNs kTwoT = 2'000'000;
  constexpr hal::TimeNs kMaxGap = 100'000'000;
  std::size_t i = 0;
  for (auto _ : st) {
    core::WindowPrediction p = ring.predict_window(t0[i], kTwoT, kMaxGap, core::WindowOrder::Cubic);
    benchmark::DoNotOptimize(p);
    i = (i + 1) & kMask;
  }
}
BENCHMARK(BM_PredictWindowCubic4k)->Name("ring/predict_window/4khz_cubic");

// Elementary functions: qfusion's deterministic versions against libm.
template <class F>
void run_unary(benchmark::State& st, const std::vector<double>& xs, F f) {
  std::size_t i = 0;
  for (auto _ : st) {
    double y = f(xs[i]);
    benchmark::DoNotOptimize(y);
    i = (i + 1) & kMask;
  }
}

const std::vector<double>& asin_inputs() {
  static const std::vector<double> v = uniform_table(-1.0, 1.0, 17);
  return v;
}
// The resolver's exp arguments are log-likelihood differences (<= 0).
const std::vector<double>& exp_inputs() {
  static const std::vector<double> v = uniform_table(-40.0, 0.0, 19);
  return v;
}

void BM_DmAsin(benchmark::State& st) {
  run_unary(st, asin_inputs(), [](double x) { return core::dm::asin(x); });
}
void BM_StdAsin(benchmark::State& st) {
  run_unary(st, asin_inputs(), [](double x) { return std::asin(x); });
}
void BM_DmExp(benchmark::State& st) {
  run_unary(st, exp_inputs(), [](double x) { return core::dm::exp(x); });
}
void BM_StdExp(benchmark::State& st) {
  run_unary(st, exp_inputs(), [](double x) { return std::exp(x); });
}
BENCHMARK(BM_DmAsin)->Name("dmath/asin");
BENCHMARK(BM_StdAsin)->Name("std/asin");
BENCHMARK(BM_DmExp)->Name("dmath/exp");
BENCHMARK(BM_StdExp)->Name("std/exp");

}  // namespace
}  // namespace qfusion::bench
