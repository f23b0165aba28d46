// One shot's readouts (one interferometer, or a quadrature pair, paper Fig. 9)
// to one resolution: each channel's readout is checked and resolved against
// the prior, then the pair is combined as configured (config.hpp DualCombine):
//   Switch:   only the channel nearest the linear part of its fringe (below);
//   Weighted: every channel resolved, the accepted ones fused by inverse
//             variance after a consistency check (qfusion mode).
#pragma once

#include <cstdint>

#include "qfusion/core/atom_model.hpp"
#include "qfusion/core/config.hpp"
#include "qfusion/core/fringe_resolver.hpp"
#include "qfusion/hal/events.hpp"

namespace qfusion::core {

// How far a reading lies from the linear part of its fringe: |x|, x = (S/N -
// offset)/C clipped to [-1, 1] (AtomModel::normalised); 2, beyond any
// reading, when the signal is NaN.
double distance_from_linear_part(const AtomModel& model, double signal);

// The pick rule, "the channel nearest the linear part of its fringe": among
// channels 0 .. channels-1 whose bit is set in mask, the one with the
// smallest distance_from_linear_part(models[ch], signals[ch]); on a tie the
// lower channel; -1 when mask holds none of them. For a quadrature pair
// (C = 1, offset 0, phi0 = 0 and pi/2) this is the paper's rule "the one with
// |S| < N sqrt(2)/2": at most one of the pair is below that threshold.
int channel_nearest_linear_part(const AtomModel* models, const double* signals, int channels,
                                std::uint8_t mask);

// A prior for the resolvers: a_prior and its variance [m/s^2, (m/s^2)^2].
struct ShotPrior {
  double a_prior = 0.0;
  double var_prior = 0.0;
};

struct CombinedShot {
  Resolution res;               // decision MissingReadout when no readout is in
  std::uint8_t used_mask = 0;   // channels whose resolution went into res
};

// One channel: a readout the model cannot produce (non-finite, |S/N| > 1.5,
// atoms negative or fractional, |S - offset| > C + 5 sigma_S) is
// RejectedBadReadout; anything else goes to the channel's resolver.
Resolution resolve_readout(const EngineConfig& cfg, const FringeResolver& resolver, const hal::ShotReadout& rd,
                           const ShotPrior& prior);

// readouts[ch] for each bit ch of mask; resolvers[ch] per configured channel.
CombinedShot combine_channels(const EngineConfig& cfg, const FringeResolver* resolvers,
                              const hal::ShotReadout* readouts, std::uint8_t mask, const ShotPrior& prior);

}  // namespace qfusion::core
