#include "bench_support.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

namespace qfusion::bench {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr hal::TimeNs kNsPerS = 1'000'000'000;


double truth_accel(double t) {
  return 2.0 + 0.5 * std::sin(2.0 * kPi * t / 37.0) + 0.2 * std::sin(2.0 * kPi * t / 11.0 + 1.0);
}

double classical_bias(double t) { return 1e-3 + 5e-4 * std::sin(2.0 * kPi * t / 3000.0); }

Stream make_stream(double warmup_s, double measured_s, double rate) {
  const core::EngineConfig cfg{};
  const double lambda = cfg.atom.wavelength_m;
  const double T = cfg.atom.half_interrogation_s;
  const double atoms = cfg.atom.atoms_nominal;
  const double phi0 = cfg.atom.phi0_rad[0];
  const double scale = 4.0 * kPi / lambda * T * T;  // k_eff T^2
  const double sigma_q = 1.0 / (scale * std::sqrt(atoms));
  const double sigma_c = cfg.classical.white_sigma;

  const double duration = warmup_s + measured_s;
  const hal::TimeNs t_start = kNsPerS;
  const auto dt_ns = static_cast<hal::TimeNs>(std::llround(1e9 / rate));
  const auto n_classical = static_cast<std::size_t>(duration * rate);
  const auto n_shots = static_cast<std::size_t>(duration);  // 1 Hz
  const hal::TimeNs trigger_offset = dt_ns / 2;             // between two samples
  // Later than the window smoother waits past the window (50 ms span,
  // engine.cpp), so the readout is what closes the shot, as engine/shot times.
  const hal::TimeNs readout_latency = 100'000'000;          // 100 ms

  std::mt19937_64 rng(20230101);
  std::normal_distribution<double> unit(0.0, 1.0);

  Stream s;
  s.warmup_s = warmup_s;
  s.measured_s = measured_s;
  s.events.reserve(n_classical + 2 * n_shots);
  for (std::size_t k = 0; k < n_classical; ++k) {
    hal::InputEvent ev;
    ev.kind = hal::InputEvent::Kind::Classical;
    ev.classical.t = t_start + static_cast<hal::TimeNs>(k) * dt_ns;
    const double t = static_cast<double>(ev.classical.t) * 1e-9;
    ev.classical.accel = truth_accel(t) + classical_bias(t) + sigma_c * unit(rng);
    ev.classical.seq = static_cast<std::uint32_t>(k);
    s.events.push_back(ev);
  }
  for (std::size_t k = 0; k < n_shots; ++k) {
    hal::InputEvent trig;
    trig.kind = hal::InputEvent::Kind::Trigger;
    trig.trigger.t = t_start + static_cast<hal::TimeNs>(k) * kNsPerS + trigger_offset;
    trig.trigger.seq = static_cast<std::uint32_t>(k);
    s.events.push_back(trig);

    const double t_mid = static_cast<double>(trig.trigger.t) * 1e-9 + T;
    const double phi = scale * (truth_accel(t_mid) + sigma_q * unit(rng)) + phi0;
    hal::InputEvent ro;
    ro.kind = hal::InputEvent::Kind::Readout;
    ro.readout.t_rx = trig.trigger.t + readout_latency;
    ro.readout.seq = trig.trigger.seq;
    ro.readout.channel = 0;
    ro.readout.signal = std::sin(phi);
    ro.readout.atoms = atoms;
    s.events.push_back(ro);
  }
  std::stable_sort(s.events.begin(), s.events.end(),
                   [](const hal::InputEvent& a, const hal::InputEvent& b) {
                     return event_time(a) < event_time(b);
                   });
  const hal::TimeNs t_warm = t_start + static_cast<hal::TimeNs>(warmup_s * 1e9);
  s.warmup_end = static_cast<std::size_t>(
      std::find_if(s.events.begin(), s.events.end(),
                   [&](const hal::InputEvent& ev) { return event_time(ev) >= t_warm; }) -
      s.events.begin());
  return s;
}

double calibrate_pair_overhead() {
  // Median of many back-to-back reads: what a pair of now() calls adds to a
  // measured stretch.
  constexpr int kSamples = 2001;
  std::vector<double> d(kSamples);
  for (int round = 0; round < 2; ++round) {  // first round warms the vDSO path
    for (auto& v : d) {
      const auto a = Timer::Clock::now();
      const auto b = Timer::Clock::now();
      v = std::chrono::duration<double>(b - a).count();
    }
  }
  std::nth_element(d.begin(), d.begin() + kSamples / 2, d.end());
  return d[kSamples / 2];
}

}  // namespace

const Stream& default_stream() {
  static const Stream s = make_stream(300.0, 1000.0, core::EngineConfig{}.classical.rate_hz);
  return s;
}

const Stream& stream_4khz() {
  // 100 s of warm-up converge the bias to ~1e-4 m/s^2 (1 Hz shots); 150 s
  // measured: 1.0 M events (48 MB) instead of the 200 Hz stream's 5.2 M.
  static const Stream s = [] {
    Stream st = make_stream(100.0, 150.0, 4000.0);
    st.rate_hz = 4000.0;
    return st;
  }();
  return s;
}

double Timer::pair_overhead_s() {
  static const double overhead = calibrate_pair_overhead();
  return overhead;
}

double Timer::seconds(Clock::time_point a, Clock::time_point b) {
  const double d = std::chrono::duration<double>(b - a).count() - pair_overhead_s();
  return d > 0.0 ? d : 0.0;
}

void CallTimes::report(benchmark::State& st, const char* name) {
  st.counters["calls_timed"] = static_cast<double>(ns_.size());
  if (ns_.empty()) return;
  std::sort(ns_.begin(), ns_.end());
  // Nearest-rank percentiles.
  auto rank = [this](double q) {
    const auto n = static_cast<double>(ns_.size());
    const auto k = static_cast<std::size_t>(std::ceil(q * n));
    return ns_[k == 0 ? 0 : k - 1];
  };
  st.counters["p50_ns"] = rank(0.50);
  st.counters["p90_ns"] = rank(0.90);
  st.counters["p99_ns"] = rank(0.99);
  st.counters["p999_ns"] = rank(0.999);
  st.counters["max_ns"] = ns_.back();
  write_histogram(name);
}

void CallTimes::write_histogram(const char* name) const {
  const char* dir = std::getenv("QFUSION_BENCH_HISTOGRAMS");
  if (dir == nullptr || *dir == '\0') return;
  const std::string path = std::string(dir) + "/" + name + ".csv";
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) {
    std::fprintf(stderr, "qfusion-bench: cannot write %s\n", path.c_str());
    return;
  }
  // Bin k holds [2^(k/8), 2^((k+1)/8)) ns; bin 0 also holds everything
  // below 1 ns (a call at the clock's resolution, its overhead subtracted).
  std::fprintf(f, "lower_ns,upper_ns,calls\n");
  std::size_t i = 0;
  for (int k = 0; i < ns_.size(); ++k) {
    const double upper = std::exp2(static_cast<double>(k + 1) / 8.0);
    std::size_t n = 0;
    while (i < ns_.size() && ns_[i] < upper) {
      ++n;
      ++i;
    }
    if (n > 0) std::fprintf(f, "%.1f,%.1f,%zu\n", k == 0 ? 0.0 : std::exp2(k / 8.0), upper, n);
  }
  std::fclose(f);
}

}  // namespace qfusion::bench
