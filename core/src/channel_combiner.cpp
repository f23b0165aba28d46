#include "qfusion/core/channel_combiner.hpp"

#include "qfusion/core/dmath.hpp"

namespace qfusion::core {
namespace {

using hal::ShotDecision;

double abs_d(double x) { return x < 0.0 ? -x : x; }

CombinedShot missing() {
  CombinedShot c;
  c.res.decision = ShotDecision::MissingReadout;
  return c;
}

CombinedShot switch_channels(const EngineConfig& cfg, const FringeResolver* resolvers,
                             const hal::ShotReadout* readouts, std::uint8_t mask, const ShotPrior& prior) {
  AtomModel models[kMaxChannels];
  double signals[kMaxChannels] = {};
  const int channels = cfg.atom.channels;
  for (int ch = 0; ch < channels; ++ch) {
    models[ch] = resolvers[ch].model();
    signals[ch] = readouts[ch].signal;
  }
  const int pick = channel_nearest_linear_part(models, signals, channels, mask);
  if (pick < 0) return missing();
  CombinedShot c;
  c.used_mask = static_cast<std::uint8_t>(1u << pick);
  c.res = resolve_readout(cfg, resolvers[pick], readouts[pick], prior);
  return c;
}

CombinedShot weighted_channels(const EngineConfig& cfg, const FringeResolver* resolvers,
                               const hal::ShotReadout* readouts, std::uint8_t mask, const ShotPrior& prior) {
  Resolution res[kMaxChannels];
  CombinedShot c;
  int accepted = 0;
  int first = -1;
  for (int ch = 0; ch < cfg.atom.channels; ++ch) {
    if (!(mask & (1u << ch))) continue;
    res[ch] = resolve_readout(cfg, resolvers[ch], readouts[ch], prior);
    if (first < 0) first = ch;
    if (res[ch].decision == ShotDecision::Accepted) {
      ++accepted;
      c.used_mask = static_cast<std::uint8_t>(c.used_mask | (1u << ch));
    }
  }
  if (first < 0) return missing();
  if (accepted <= 1) {
    c.res = accepted == 0 ? res[first] : res[c.used_mask == 1u ? 0 : 1];
    return c;
  }
  const Resolution& r0 = res[0];
  const Resolution& r1 = res[1];
  const double d = r0.a_q - r1.a_q;
  const double vsum = r0.var_q + r1.var_q;
  if (cfg.mode == Mode::QFusion && !(d * d <= cfg.resolver.residual_sigma * cfg.resolver.residual_sigma * vsum)) {
    c.res = r0.var_q <= r1.var_q ? r0 : r1;
    c.res.decision = ShotDecision::RejectedInconsistent;
    c.used_mask = 0;
    return c;
  }
  const double w0 = 1.0 / r0.var_q, w1 = 1.0 / r1.var_q;
  Resolution fused = r0.var_q <= r1.var_q ? r0 : r1;  // (s, n) of the sharper one
  fused.var_q = 1.0 / (w0 + w1);
  fused.a_q = (w0 * r0.a_q + w1 * r1.a_q) * fused.var_q;
  fused.residual = fused.a_q - prior.a_prior;
  const double pw = r0.p_wrong + r1.p_wrong;  // union bound
  fused.p_wrong = pw < 1.0 ? pw : 1.0;
  fused.margin = r0.margin < r1.margin ? r0.margin : r1.margin;
  c.res = fused;
  return c;
}

}  // namespace

double distance_from_linear_part(const AtomModel& model, double signal) {
  const double x = abs_d(model.normalised(signal));
  return dm::is_finite(x) ? x : 2.0;
}

int channel_nearest_linear_part(const AtomModel* models, const double* signals, int channels,
                                std::uint8_t mask) {
  int pick = -1;
  double best = 2.0;
  for (int ch = 0; ch < channels; ++ch) {
    if (!(mask & (1u << ch))) continue;
    const double d = distance_from_linear_part(models[ch], signals[ch]);
    if (pick < 0 || d < best) {
      pick = ch;
      best = d;
    }
  }
  return pick;
}

Resolution resolve_readout(const EngineConfig& cfg, const FringeResolver& resolver, const hal::ShotReadout& rd,
                           const ShotPrior& prior) {
  // atoms == 0 means "not reported" (the nominal N is used); a negative or
  // fractional atom number, or a signal far outside [-1, 1], is not a fringe
  // reading and may not reach the resolver.
  const bool atoms_ok = rd.atoms == 0.0 || rd.atoms >= 1.0;
  // A signal beyond the fringe (|S - offset| > C by more than 5 sigma of the
  // signal noise) cannot come from the model: a wrong offset or contrast.
  const AtomModel& m = resolver.model();
  const double n_atoms = rd.atoms > 0.0 ? rd.atoms : cfg.atom.atoms_nominal;
  const double sig_noise =
      cfg.quantum.model == QuantumNoise::Detection ? cfg.quantum.detection_sigma : 1.0 / dm::sqrt(n_atoms);
  const double beyond = abs_d(rd.signal - m.offset()) - m.contrast();
  if (!dm::is_finite(rd.signal) || !dm::is_finite(rd.atoms) || !atoms_ok || abs_d(rd.signal) > 1.5 ||
      beyond > 5.0 * sig_noise) {
    Resolution bad;
    bad.decision = ShotDecision::RejectedBadReadout;
    return bad;
  }
  return resolver.resolve(rd.signal, rd.atoms, prior.a_prior, prior.var_prior);
}

CombinedShot combine_channels(const EngineConfig& cfg, const FringeResolver* resolvers,
                              const hal::ShotReadout* readouts, std::uint8_t mask, const ShotPrior& prior) {
  if (cfg.atom.channels == 1 || cfg.dual == DualCombine::Switch) {
    return switch_channels(cfg, resolvers, readouts, mask, prior);
  }
  return weighted_channels(cfg, resolvers, readouts, mask, prior);
}

}  // namespace qfusion::core
