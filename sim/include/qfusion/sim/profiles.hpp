// Truth profiles for the stress studies, built on any base TruthProfile:
// deterministic components with analytic a, da/dt, v and p are added on top
// of the base's state, so v and p stay exact for the added part.
//
//   VibrationTruth  base + sum_k A_k sin(2 pi f_k (t - t0) + phi_k)
//                   (platform vibration: a few tones of 5-50 Hz)
//   SledTruth       base + a rocket-sled specific force: piecewise-constant
//                   jerk ramps between sustained +-A plateaus
//
// Each per-run random parameter is drawn at construction from the run's
// Stream::TruthExtra generator, so the base profile's own stream (and so the
// paired comparison with the plain base profile) is untouched.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "qfusion/hal/events.hpp"
#include "qfusion/sim/truth.hpp"

namespace qfusion::sim {

struct VibrationConfig {
  int tones = 3;                  // number of sinusoids
  double f_min_hz = 5.0;          // frequencies log-uniform in [f_min, f_max]
  double f_max_hz = 50.0;
  double max_amplitude = 5.0;     // sum of the amplitudes at most this [m/s^2]: A_k ~ U(0, max / tones)
};

struct Tone {
  double amplitude = 0.0;  // [m/s^2]
  double frequency_hz = 0.0;
  double phase_rad = 0.0;
};

class VibrationTruth final : public TruthProfile {
 public:
  // Tones drawn from `seed` (the run's TruthExtra stream).
  VibrationTruth(std::unique_ptr<TruthProfile> base, const VibrationConfig& cfg, std::uint64_t seed);
  // Explicit tones (tests).
  VibrationTruth(std::unique_ptr<TruthProfile> base, std::vector<Tone> tones);

  void advance(std::span<const hal::TimeNs> times, std::span<TruthPoint> out) override;
  TruthPoint state() const override;
  // Each tone through the filter's exact gain H(f_k); the base as it does.
  void set_sensor_filter(const AntiAliasFilter& f) override;

  const std::vector<Tone>& tones() const { return tones_; }
  // The tones' own a, da/dt, v, p at t (v = p = 0 at the start).
  TruthPoint added(hal::TimeNs t) const;

 private:
  std::unique_ptr<TruthProfile> base_;
  std::vector<Tone> tones_;
  struct StartPhase {
    double s0 = 0.0, c0 = 1.0;
  };
  std::vector<StartPhase> start_;      // sin, cos of each tone's phase_rad
  std::vector<AntiAliasGain> gains_;  // H(f_k), with a sensor filter set
  hal::TimeNs t0_ = 0;
  TruthPoint last_added_{};
};

struct SledConfig {
  double accel = 50.0;       // plateau level A [m/s^2]
  double jerk = 100.0;       // ramp jerk [m/s^3]: 0 -> A in A / jerk = 0.5 s
  double hold_min_s = 5.0;   // each plateau lasts U(hold_min, hold_max)
  double hold_max_s = 15.0;
  double coast_min_s = 2.0;  // zero-force coast between cycles U(coast_min, coast_max)
  double coast_max_s = 10.0;
};

// One cycle: ramp 0 -> +A, hold, ramp +A -> -A, hold, ramp -A -> 0, coast;
// cycles repeat for the whole run. Within a segment the jerk is constant, so
// a is linear and v, p are its exact integrals.
class SledTruth final : public TruthProfile {
 public:
  struct Segment {
    double t0 = 0.0;    // start, seconds after the profile start
    double a0 = 0.0, v0 = 0.0, p0 = 0.0;
    double jerk = 0.0;
  };

  // Segments drawn from `seed` to cover `duration_s` (then a coast forever).
  SledTruth(std::unique_ptr<TruthProfile> base, const SledConfig& cfg, double duration_s, std::uint64_t seed);

  void advance(std::span<const hal::TimeNs> times, std::span<TruthPoint> out) override;
  TruthPoint state() const override;
  // The sled's force delayed exactly by the group delay (zero before the
  // start); the base as it does.
  void set_sensor_filter(const AntiAliasFilter& f) override;

  const std::vector<Segment>& segments() const { return segs_; }
  // The sled's own a, da/dt, v, p at t.
  TruthPoint added(hal::TimeNs t) const;

 private:
  TruthPoint eval(double tau, std::size_t& seg) const;

  std::unique_ptr<TruthProfile> base_;
  std::vector<Segment> segs_;
  hal::TimeNs t0_ = 0;
  std::size_t seg_ = 0;  // segment of the last evaluated time (times only move forward)
  bool sensed_ = false;
  double delay_s_ = 0.0;
  std::size_t seg_delayed_ = 0;  // segment of the last evaluated delayed time
  TruthPoint last_added_{};
};

}  // namespace qfusion::sim
