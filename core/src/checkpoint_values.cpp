// The value checks of a decoded checkpoint (checkpoint_values.hpp): a
// checkpoint whose CRC matches can still hold values no engine produces.
#include "checkpoint_values.hpp"

#include "qfusion/core/dmath.hpp"
#include "qfusion/core/dynamics_estimate.hpp"
#include "qfusion/core/filter_state.hpp"
#include "qfusion/core/fringe_tracker.hpp"
#include "qfusion/core/limits.hpp"
#include "qfusion/core/phase_diversity.hpp"

namespace qfusion::core {
namespace {

bool flag_ok(std::uint8_t f) { return f <= 1u; }

// Bounds no engine state reaches (docs/fuzzing.md, finding 3): a finite but
// huge bias overflowed the resolver's fringe number, a scale factor near -1
// divides by 1 + s, times beyond the engine's input range (+-2^62 ns)
// overflow its differences, a non-PSD covariance gives NaN sigmas.
constexpr double kMaxBias = kClassicalFullScale;  // the classical frame's range [m/s^2]
constexpr double kMaxScale = 0.5;
constexpr double kMaxNavA = 1e4;        // |a_c - b| / (1 + s) <= 4000 / 0.5 [m/s^2]
constexpr double kMaxNavV = 1e15;       // kMaxNavA over 2^63 ns is 9.2e13 m/s
constexpr double kMaxNavP = 1e30;       // and 4.3e23 m

// The fringe estimate (fringe_tracker.hpp): the tracker clips O to [-1, 1]
// and C to [0.05, 1.5] after each update and a refused shot can predict it a
// rate times a shot gap beyond; the estimate in use is always a clipped one
// (or the configured atom.offset / atom.contrast). A contrast at or below 0
// would divide by zero in the signal inversion (atom_model.cpp).
constexpr double kMaxFringeLevel = 2.0;      // |O|, C of the tracker
constexpr double kMinFringeContrast = 0.01;  // C of the tracker
constexpr double kMaxFringeInUse = 1.5;      // |O| <= 1, 0 < C <= 1.5 in use
constexpr double kMaxFringeRate = 1.0;       // |dO/dt|, |dC/dt| [1/s]: a full fringe per second
// Far beyond any knowledge of an O(1) quantity, and finite after a
// prediction over any outage (a rate variance times an outage^2).
constexpr double kMaxFringeVar = 1e12;
constexpr double kMaxTimeS = static_cast<double>(kMaxAbsTimeNs) * 1e-9;

bool within(double v, double bound) { return v >= -bound && v <= bound; }

template <int N>
bool all_finite(const double (&a)[N]) {
  for (double v : a) {
    if (!dm::is_finite(v)) return false;
  }
  return true;
}

// Symmetric with a non-negative diagonal no larger than max_var (row-major N x N).
template <int N>
bool symmetric(const double* P, double max_var) {
  for (int i = 0; i < N; ++i) {
    if (!(P[i * N + i] >= 0.0 && P[i * N + i] <= max_var)) return false;
    for (int j = 0; j < i; ++j) {
      if (P[i * N + j] != P[j * N + i]) return false;
    }
  }
  return true;
}

// Positive semi-definite up to 1e-9 of the largest variance: P + eps I has
// an LDL^T factorisation with positive pivots (P row-major N x N, symmetric,
// diagonal >= 0). The filter's P is row-major too (filter_state.hpp).
template <int N>
bool psd(const double* P) {
  const auto at = [P](int i, int j) { return P[i * N + j]; };
  double m = 0.0;
  for (int i = 0; i < N; ++i) m = at(i, i) > m ? at(i, i) : m;
  if (m == 0.0) {
    for (int i = 0; i < N; ++i) {
      for (int j = i + 1; j < N; ++j) {
        if (at(i, j) != 0.0) return false;
      }
    }
    return true;
  }
  const double eps = 1e-9 * m;
  double L[N][N] = {};
  double D[N] = {};
  for (int j = 0; j < N; ++j) {
    double d = at(j, j) + eps;
    for (int k = 0; k < j; ++k) d -= L[j][k] * L[j][k] * D[k];
    if (!(d > 0.0)) return false;
    D[j] = d;
    for (int i = j + 1; i < N; ++i) {
      double v = at(i, j);
      for (int k = 0; k < j; ++k) v -= L[i][k] * L[j][k] * D[k];
      L[i][j] = v / d;
    }
  }
  return true;
}

bool all_zero(const FringeSnapshot& f) {
  for (double v : f.x) {
    if (v != 0.0) return false;
  }
  for (double v : f.P) {
    if (v != 0.0) return false;
  }
  return f.started == 0 && f.t_s == 0.0 && f.offset == 0.0 && f.contrast == 0.0 && f.var_offset == 0.0 &&
         f.var_contrast == 0.0 && f.cov == 0.0;
}

// One channel's fringe estimate as a tracking engine leaves it.
bool fringe_ok(const FringeSnapshot& f) {
  if (!all_finite(f.x) || !all_finite(f.P)) return false;
  const double nums[] = {f.t_s, f.offset, f.contrast, f.var_offset, f.var_contrast, f.cov};
  if (!all_finite(nums)) return false;
  if (!symmetric<4>(f.P, kMaxFringeVar) || !psd<4>(f.P)) return false;
  if (!within(f.x[0], kMaxFringeLevel) || !(f.x[1] >= kMinFringeContrast && f.x[1] <= kMaxFringeLevel) ||
      !within(f.x[2], kMaxFringeRate) || !within(f.x[3], kMaxFringeRate)) {
    return false;
  }
  if (!flag_ok(f.started) || f.outlier_run >= FringeTracker::kReinflateAfter || !within(f.t_s, kMaxTimeS)) {
    return false;
  }
  if (!within(f.offset, 1.0) || !(f.contrast > 0.0 && f.contrast <= kMaxFringeInUse)) return false;
  const double in_use[4] = {f.var_offset, f.cov, f.cov, f.var_contrast};
  return symmetric<2>(in_use, kMaxFringeVar) && psd<2>(in_use);
}

// An interval estimator (prior_error.hpp): intervals are int64 ns.
bool jitter_ok(const JitterSnapshot& j) {
  const double max_interval_s = 2.0 * kMaxTimeS;
  return j.n >= 0 && flag_ok(j.skip_next) && dm::is_finite(j.mean_s) && dm::is_finite(j.var_s2) && j.mean_s >= 0.0 &&
         j.mean_s <= max_interval_s && j.var_s2 >= 0.0 && j.var_s2 <= max_interval_s * max_interval_s;
}

// The window smoother: finite numbers, a q the configuration accepts, a
// forward filter that has run on that q only if there is one, counts an
// engine reaches (a block is at most 512 samples: 0.1 s at 4 kHz is 400).
bool smoother_ok(const SmootherSnapshot& w) {
  const double v[] = {w.q, w.fwd_a, w.fwd_j, w.fwd_nis, w.dyn_q, w.dyn_sum, w.dyn_m0, w.dyn_m1};
  for (double x : v) {
    if (!dm::is_finite(x)) return false;
  }
  return w.q >= 0.0 && w.q <= 1e30 && w.fwd_nis >= 0.0 && flag_ok(w.fwd_have) && flag_ok(w.dyn_have_t) &&
         (w.q > 0.0 || w.fwd_n == 0) && w.dyn_blocks >= 0 && w.dyn_blocks <= DynamicsEstimate::kWarmup &&
         w.dyn_count < 100000u && w.dyn_means <= 2;
}

// A checkpoint whose CRC matches can still hold values no engine produces
// (a bug, or a crafted file): those are refused, never restored.
}  // namespace

bool checkpoint_values_ok(const EngineSnapshot& s) {
  if (!all_finite(s.x) || !all_finite(s.P)) return false;
  if (!symmetric<state::kCount>(s.P, std::numeric_limits<double>::max())) return false;
  const double nums[] = {s.identity.half_interrogation_s, s.identity.wavelength_m, s.last_classical_accel,
                         s.nav_a, s.nav_v, s.nav_p};
  for (double v : nums) {
    if (!dm::is_finite(v)) return false;
  }
  using namespace state;
  if (!within(s.x[kConstBias], kMaxBias) || !within(s.x[kGmBias], kMaxBias) || !within(s.x[kScale], kMaxScale)) {
    return false;
  }
  if (!(s.P[flat(kConstBias, kConstBias)] <= kMaxBias * kMaxBias && s.P[flat(kGmBias, kGmBias)] <= kMaxBias * kMaxBias &&
        s.P[flat(kScale, kScale)] <= kMaxScale * kMaxScale)) {
    return false;
  }
  if (!psd<state::kCount>(s.P)) return false;
  if (!within(s.last_classical_accel, kMaxBias) || !within(s.nav_a, kMaxNavA) || !within(s.nav_v, kMaxNavV) ||
      !within(s.nav_p, kMaxNavP)) {
    return false;
  }
  const std::int64_t times[] = {s.engine_t_ns, s.filter_t_ns, s.last_accepted_t_ns, s.last_classical_t_ns,
                                s.last_trigger_t_ns, s.nav_t_ns};
  for (std::int64_t t : times) {
    if (!time_in_range(t)) return false;
  }
  const std::uint8_t flags[] = {s.identity.estimate_scale_factor, s.identity.estimate_fringe, s.filter_started,
                                s.have_accepted_shot, s.have_classical, s.have_trigger, s.nav_started};
  for (std::uint8_t f : flags) {
    if (!flag_ok(f)) return false;
  }
  if (!(s.identity.mode <= static_cast<std::uint8_t>(Mode::QFusion) && s.identity.channels >= 1 &&
        s.identity.channels <= kMaxChannels && s.config_hash == identity_hash(s.identity))) {
    return false;
  }
  // Only qfusion mode tracks the fringe; a channel it does not track is all zero.
  if (s.identity.estimate_fringe != 0 && s.identity.mode != static_cast<std::uint8_t>(Mode::QFusion)) return false;
  for (int ch = 0; ch < kMaxChannels; ++ch) {
    const bool tracked = s.identity.estimate_fringe != 0 && ch < s.identity.channels;
    if (tracked ? !fringe_ok(s.fringe[ch]) : !all_zero(s.fringe[ch])) return false;
  }
  const bool phase_ok = s.phase_n >= 0 && s.phase_n <= PhaseDiversity::kWindow && dm::is_finite(s.phase_cos) &&
                        dm::is_finite(s.phase_sin) && s.phase_cos * s.phase_cos + s.phase_sin * s.phase_sin <= 1.0 + 1e-9;
  const bool blend_ok = flag_ok(s.blend_have) && dm::is_finite(s.blend_bias);
  return phase_ok && blend_ok && jitter_ok(s.classical_jitter) && jitter_ok(s.trigger_jitter) && smoother_ok(s.smoother);
}

}  // namespace qfusion::core
