// Atom interferometer (quantum accelerometer) model: 1 Hz shots, each
// measuring the sensitivity-weighted specific force over [t, t + 2T] through
// core::AtomModel's forward model S/N = offset + C sin(k_eff a T^2 + phi0),
// with one of three noise models (the same enum as the engine's):
//   Acceleration  paper eq 3.2: a_eff + N(0, sigma_q^2), then the forward model;
//   Projection    exact binomial atom counting: p = (1 + y)/2 with y the
//                 noise-free signal, k ~ Binomial(N, p), S/N = 2k/N - 1;
//   Detection     the noise-free signal plus N(0, sigma_det^2).
// Optionally two channels (phi0 = 0 and pi/2, paper Fig. 9) on one trigger,
// each with its own noise.
#pragma once

#include <cstdint>

#include "qfusion/core/atom_model.hpp"
#include "qfusion/core/config.hpp"
#include "qfusion/hal/events.hpp"
#include "qfusion/sim/rng.hpp"

namespace qfusion::sim {

struct AtomSensorConfig {
  // The engine's own structs, copied into its EngineConfig (engine_config()),
  // so the simulator and the engine agree on the sensor by construction.
  core::AtomConfig atom{};
  core::QuantumNoiseConfig noise{};  // the engine's defaults (detection sigma 1/sqrt(N))
  double shot_period_s = 1.0;        // trigger n at t_start + n * period + offset
  double trigger_offset_s = 1.3e-3;  // keeps the shot window off the classical sample instants
  double readout_latency_s = 20e-3;  // readout arrives at t_trigger + 2T + latency
  int window_substeps = 8;           // Simpson sub-intervals of the truth window average
};

struct ChannelTruth {
  double phi0 = 0.0;
  double a_sensed = 0.0;      // a fed to the forward model (a_eff + noise for Acceleration)
  double phase = 0.0;         // true phase k_eff a_eff T^2 + phi0 [rad]
  double signal_clean = 0.0;  // noise-free S/N at a_eff
  double signal = 0.0;        // measured S/N (what the readout carries)
  std::uint64_t count = 0;    // Projection: atoms counted in the "+" port
  // The true (s, n): the candidate of the inverse for the MEASURED signal
  // nearest to the true a_eff. An engine choice that differs is a wrong fringe.
  std::int8_t branch = 1;
  std::int32_t n = 0;
  double a_candidate = 0.0;   // that candidate's acceleration
};

struct ShotTruth {
  std::uint32_t seq = 0;
  hal::TimeNs t_trigger = 0;
  hal::TimeNs t_readout = 0;
  double a_eff = 0.0;          // (1/T^2) int g(tau) a(t + tau) dtau, the truth the atoms see
  double bias = 0.0;           // classical b_const + b_gm at the last classical sample before the trigger
  int channels = 1;
  ChannelTruth ch[core::kMaxChannels]{};
};

// The candidate of the inverse for `signal` nearest to a_true (ties: s = +1).
core::FringeCandidate true_fringe(const core::AtomModel& model, double signal, double a_true);

class AtomSensor {
 public:
  AtomSensor(const AtomSensorConfig& cfg, std::uint64_t seed);

  // Measures one shot of true a_eff: fills truth.a_eff, truth.channels and
  // truth.ch[], and out[c].channel/signal/atoms for c < channels (the caller
  // sets seq and t_rx). Draws from the atom stream in channel order.
  void measure(double a_eff, ShotTruth& truth, hal::ShotReadout* out);

  const core::AtomModel& model(int channel) const { return models_[channel]; }
  int channels() const { return cfg_.atom.channels; }
  double sigma_q() const { return sigma_q_; }  // Acceleration model sigma [m/s^2]
  std::uint64_t atoms() const { return atoms_; }
  const AtomSensorConfig& config() const { return cfg_; }

 private:
  AtomSensorConfig cfg_{};
  core::AtomModel models_[core::kMaxChannels]{};
  Xoshiro256pp rng_;
  double sigma_q_ = 0.0;
  std::uint64_t atoms_ = 0;
};

}  // namespace qfusion::sim
