#include "qfusion/sim/atom_sensor.hpp"

#include <initializer_list>

#include "qfusion/core/dmath.hpp"
#include "qfusion/core/fringe_resolver.hpp"
#include "qfusion/sim/binomial.hpp"

namespace qfusion::sim {

namespace dm = core::dm;

core::FringeCandidate true_fringe(const core::AtomModel& model, double signal, double a_true) {
  const double th = model.theta(signal);
  core::FringeCandidate best{};
  double best_err = -1.0;
  for (int branch : {1, -1}) {
    const auto n = static_cast<std::int32_t>(dm::round_half_away(model.fringe_float(a_true, th, branch)));
    // The rounded n is the nearest on this branch; check its neighbours too,
    // so a rounding disagreement between fringe_float and accel cannot matter.
    for (std::int32_t dn = -1; dn <= 1; ++dn) {
      const double a = model.accel(th, branch, n + dn);
      const double err = a > a_true ? a - a_true : a_true - a;
      if (best_err < 0.0 || err < best_err) {
        best_err = err;
        best.accel = a;
        best.branch = static_cast<std::int8_t>(branch);
        best.n = n + dn;
      }
    }
  }
  return best;
}

AtomSensor::AtomSensor(const AtomSensorConfig& cfg, std::uint64_t seed) : cfg_(cfg), rng_(seed) {
  const auto& a = cfg.atom;
  for (int c = 0; c < core::kMaxChannels; ++c) {
    models_[c] = core::AtomModel(a.wavelength_m, a.half_interrogation_s, a.phi0_rad[c], a.contrast, a.offset);
  }
  atoms_ = static_cast<std::uint64_t>(dm::round_half_away(a.atoms_nominal));
  sigma_q_ = core::paper_sigma_q(models_[0], cfg.noise, a.atoms_nominal);
}

void AtomSensor::measure(double a_eff, ShotTruth& truth, hal::ShotReadout* out) {
  truth.a_eff = a_eff;
  truth.channels = cfg_.atom.channels;
  const double n_atoms = static_cast<double>(atoms_);
  for (int c = 0; c < cfg_.atom.channels; ++c) {
    const core::AtomModel& m = models_[c];
    ChannelTruth& ct = truth.ch[c];
    ct.phi0 = m.phi0();
    ct.phase = m.phase(a_eff);
    ct.signal_clean = m.signal_from_phase(ct.phase);
    ct.a_sensed = a_eff;
    ct.count = 0;
    switch (cfg_.noise.model) {
      case core::QuantumNoise::Acceleration:
        ct.a_sensed = a_eff + sigma_q_ * rng_.gaussian();
        ct.signal = m.signal(ct.a_sensed);
        break;
      case core::QuantumNoise::Projection: {
        const double p = 0.5 * (1.0 + ct.signal_clean);
        ct.count = binomial(rng_, atoms_, p);
        ct.signal = 2.0 * static_cast<double>(ct.count) / n_atoms - 1.0;
        break;
      }
      case core::QuantumNoise::Detection:
        ct.signal = ct.signal_clean + cfg_.noise.detection_sigma * rng_.gaussian();
        break;
    }
    const core::FringeCandidate tf = true_fringe(m, ct.signal, a_eff);
    ct.branch = tf.branch;
    ct.n = tf.n;
    ct.a_candidate = tf.accel;
    out[c].channel = static_cast<std::uint8_t>(c);
    out[c].signal = ct.signal;
    out[c].atoms = n_atoms;
  }
}

}  // namespace qfusion::sim
