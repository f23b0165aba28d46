#include "qfusion/sim/profiles.hpp"

#include <utility>

#include "qfusion/core/dmath.hpp"
#include "qfusion/sim/contract.hpp"
#include "qfusion/sim/rng.hpp"

namespace qfusion::sim {

namespace dm = core::dm;

namespace {

void add_to(TruthPoint& p, const TruthPoint& d) {
  p.a += d.a;
  p.jerk += d.jerk;
  p.v += d.v;
  p.p += d.p;
  p.a_sensed += d.a_sensed;
}

}  // namespace

// --- VibrationTruth -----------------------------------------------------------

VibrationTruth::VibrationTruth(std::unique_ptr<TruthProfile> base, std::vector<Tone> tones)
    : base_(std::move(base)), tones_(std::move(tones)) {
  if (!base_) contract_violation("VibrationTruth: no base profile");
  t0_ = base_->state().t;
  for (const Tone& k : tones_) start_.push_back(StartPhase{dm::sin(k.phase_rad), dm::cos(k.phase_rad)});
  last_added_ = added(t0_);
}

VibrationTruth::VibrationTruth(std::unique_ptr<TruthProfile> base, const VibrationConfig& cfg, std::uint64_t seed)
    : VibrationTruth(std::move(base), [&] {
        if (cfg.tones < 0 || !(cfg.f_min_hz > 0.0) || !(cfg.f_max_hz >= cfg.f_min_hz) || !(cfg.max_amplitude >= 0.0)) {
          contract_violation("VibrationConfig: tones >= 0, 0 < f_min <= f_max, max_amplitude >= 0");
        }
        Xoshiro256pp rng(seed);
        std::vector<Tone> t;
        const double lmin = dm::log(cfg.f_min_hz);
        const double lmax = dm::log(cfg.f_max_hz);
        for (int k = 0; k < cfg.tones; ++k) {
          Tone tone;
          tone.frequency_hz = dm::exp(lmin + (lmax - lmin) * rng.uniform());
          tone.amplitude = cfg.max_amplitude / static_cast<double>(cfg.tones) * rng.uniform();
          tone.phase_rad = dm::kTwoPi * rng.uniform();
          t.push_back(tone);
        }
        return t;
      }()) {}

TruthPoint VibrationTruth::added(hal::TimeNs t) const {
  TruthPoint d{};
  d.t = t;
  const double tau = ns_to_s(t - t0_);
  for (std::size_t i = 0; i < tones_.size(); ++i) {
    const Tone& k = tones_[i];
    const double w = dm::kTwoPi * k.frequency_hz;
    const double ph = w * tau + k.phase_rad;
    const double s = dm::sin(ph);
    const double c = dm::cos(ph);
    const double s0 = start_[i].s0;  // sin and cos of the start phase, once
    const double c0 = start_[i].c0;
    const double A = k.amplitude;
    if (!gains_.empty()) d.a_sensed += A * (gains_[i].re * s + gains_[i].im * c);
    d.a += A * s;
    d.jerk += A * w * c;
    d.v += (A / w) * (c0 - c);
    d.p += (A / w) * c0 * tau - (A / (w * w)) * (s - s0);
  }
  return d;
}

void VibrationTruth::advance(std::span<const hal::TimeNs> times, std::span<TruthPoint> out) {
  base_->advance(times, out);
  for (std::size_t i = 0; i < times.size(); ++i) {
    last_added_ = added(times[i]);
    add_to(out[i], last_added_);
  }
}

void VibrationTruth::set_sensor_filter(const AntiAliasFilter& f) {
  base_->set_sensor_filter(f);
  gains_.clear();
  if (!f.on()) return;
  for (const Tone& k : tones_) gains_.push_back(f.gain(k.frequency_hz));
}

TruthPoint VibrationTruth::state() const {
  TruthPoint s = base_->state();
  add_to(s, last_added_);
  return s;
}

// --- SledTruth ------------------------------------------------------------------

SledTruth::SledTruth(std::unique_ptr<TruthProfile> base, const SledConfig& cfg, double duration_s, std::uint64_t seed)
    : base_(std::move(base)) {
  if (!base_) contract_violation("SledTruth: no base profile");
  if (!(cfg.accel >= 0.0) || !(cfg.jerk > 0.0) || !(cfg.hold_min_s >= 0.0) || !(cfg.hold_max_s >= cfg.hold_min_s) ||
      !(cfg.coast_min_s >= 0.0) || !(cfg.coast_max_s >= cfg.coast_min_s) || !(duration_s >= 0.0)) {
    contract_violation("SledConfig: accel >= 0, jerk > 0, 0 <= min <= max for holds and coasts");
  }
  t0_ = base_->state().t;
  Xoshiro256pp rng(seed);
  Segment cur{};
  auto push = [&](double jerk, double length) {
    cur.jerk = jerk;
    segs_.push_back(cur);
    // Exact end state of the segment.
    const double h = length;
    cur.p0 += cur.v0 * h + cur.a0 * h * h / 2.0 + jerk * h * h * h / 6.0;
    cur.v0 += cur.a0 * h + jerk * h * h / 2.0;
    cur.a0 += jerk * h;
    cur.t0 += h;
  };
  const double A = cfg.accel;
  const double J = cfg.jerk;
  auto draw = [&](double lo, double hi) { return lo + (hi - lo) * rng.uniform(); };
  while (cur.t0 <= duration_s) {
    push(J, A / J);                                    // 0 -> +A
    cur.a0 = A;                                        // (exact plateau level)
    push(0.0, draw(cfg.hold_min_s, cfg.hold_max_s));   // hold +A
    push(-J, 2.0 * A / J);                             // +A -> -A
    cur.a0 = -A;
    push(0.0, draw(cfg.hold_min_s, cfg.hold_max_s));   // hold -A
    push(J, A / J);                                    // -A -> 0
    cur.a0 = 0.0;
    push(0.0, draw(cfg.coast_min_s, cfg.coast_max_s)); // coast
  }
  cur.jerk = 0.0;
  segs_.push_back(cur);  // coast forever
  last_added_ = added(t0_);
}

TruthPoint SledTruth::eval(double tau, std::size_t& seg) const {
  while (seg + 1 < segs_.size() && segs_[seg + 1].t0 <= tau) ++seg;
  const Segment& s = segs_[seg];
  const double h = tau - s.t0;
  TruthPoint d{};
  d.a = s.a0 + s.jerk * h;
  d.jerk = s.jerk;
  d.v = s.v0 + s.a0 * h + s.jerk * h * h / 2.0;
  d.p = s.p0 + s.v0 * h + s.a0 * h * h / 2.0 + s.jerk * h * h * h / 6.0;
  return d;
}

TruthPoint SledTruth::added(hal::TimeNs t) const {
  std::size_t seg = 0;
  TruthPoint d = eval(ns_to_s(t - t0_), seg);
  d.t = t;
  if (sensed_) {
    const double td = ns_to_s(t - t0_) - delay_s_;
    std::size_t sd = 0;
    d.a_sensed = td < 0.0 ? 0.0 : eval(td, sd).a;
  }
  return d;
}

void SledTruth::set_sensor_filter(const AntiAliasFilter& f) {
  base_->set_sensor_filter(f);
  sensed_ = f.on();
  delay_s_ = f.group_delay_s();
  seg_delayed_ = 0;
}

void SledTruth::advance(std::span<const hal::TimeNs> times, std::span<TruthPoint> out) {
  base_->advance(times, out);
  for (std::size_t i = 0; i < times.size(); ++i) {
    const double tau = ns_to_s(times[i] - t0_);
    last_added_ = eval(tau, seg_);
    last_added_.t = times[i];
    if (sensed_) {
      // The sled starts from rest: no force before its start.
      const double td = tau - delay_s_;
      last_added_.a_sensed = td < 0.0 ? 0.0 : eval(td, seg_delayed_).a;
    }
    add_to(out[i], last_added_);
  }
}

TruthPoint SledTruth::state() const {
  TruthPoint s = base_->state();
  add_to(s, last_added_);
  return s;
}

}  // namespace qfusion::sim
