// qfusion-hil-check nav: the navigation frames of a run against the truth,
// each bounded by its own sigma.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "hil_check.hpp"
#include "qfusion/protocol/can_codec.hpp"
#include "qfusion/protocol/nav_codec.hpp"

namespace qfusion::hilcheck {

// The navigation sets on the bus: decoded (CRC, counter, layout), one per
// nav_every classical samples (the configured [output] navigation_rate_hz),
// SampleCounter advancing by exactly nav_every from set to set, and their
// velocity / position against the truth acceleration integrated with the
// engine's trapezoid rule from the first classical sample on the bus (where
// the daemon's navigation starts: v = p = 0; no origin reset in this run,
// checked by NavResets = 0) over the frames' receive stamps.
// Bound: the transmitted sigma is an upper bound of the error's std (the
// correlated part adds linearly, core/nav_sigma.hpp); |error| <= max_z sigma
// (4: P(|N(0,1)| > 4) = 6e-5 per set for a consistent sigma, while a sigma
// 4x too small fails at the first sets, where the initial bias error dominates)
// plus the wire's LSB. Sets whose sigma is saturated or not known are not
// compared; at least min_compared of them must be.
int nav_check(const std::string& cfg_path, const std::string& truth_path, const std::string& cap_path, double max_z,
              double min_compared) {
  TruthInputs in;
  if (!load_truth_inputs(cfg_path, truth_path, cap_path, in)) return 2;
  const proto::FrameIds ids = in.cfg.can.ids;
  const std::uint32_t every = proto::nav_every(in.cfg.engine.classical.rate_hz, in.cfg.output.navigation_rate_hz);
  check(every > 0, "the configuration sends navigation frames (every " + std::to_string(every) + " samples)");
  if (every == 0) return 1;
  proto::Decoder dec(ids, static_cast<std::int64_t>(std::llround(1e9 / in.cfg.engine.classical.rate_hz)));
  proto::NavAssembler na(ids);
  // Truth integrated per accepted classical sample, by seq (low 16 bits: the set's time of validity).
  struct Truth {
    std::uint32_t seq;
    double v, p;
  };
  std::vector<Truth> truth;
  bool have = false;
  hal::TimeNs t_prev = 0;
  double a_prev = 0, v = 0, p = 0;
  std::uint64_t sets = 0, compared = 0, over = 0, skipped = 0, unmatched = 0, bad_step = 0, resets = 0;
  double worst_v = 0, worst_p = 0;
  bool have_set = false;
  std::uint16_t last_counter = 0;
  std::size_t ti = 0;
  for (const auto& r : in.cap) {
    if (r.frame.id == ids.classical || r.frame.id == ids.classical_batch) {
      hal::InputEvent evs[proto::kMaxFrameEvents];
      int n = 0;
      if (dec.decode(r.frame, r.t, hal::TimeSource::Kernel, 0, evs, n) != proto::Reject::None) continue;
      for (int i = 0; i < n; ++i) {
        const auto it = in.ct.find(evs[i].classical.seq);
        const double a = it == in.ct.end() ? a_prev : it->second.a;
        const hal::TimeNs t = evs[i].classical.t;
        if (have) {
          const double dt = static_cast<double>(t - t_prev) * 1e-9;
          const double v_new = v + 0.5 * (a_prev + a) * dt;
          p += 0.5 * (v + v_new) * dt;
          v = v_new;
        }
        have = true;
        t_prev = t;
        a_prev = a;
        truth.push_back({evs[i].classical.seq, v, p});
      }
    } else if (r.frame.id == ids.navigation) {
      proto::NavReadback b;
      if (!na.push(r.frame, b)) continue;
      sets++;
      const auto sc = static_cast<std::uint16_t>(b.state.seq);
      if (have_set && static_cast<std::uint16_t>(sc - last_counter) != every) bad_step++;
      have_set = true;
      last_counter = sc;
      resets += b.state.resets;
      while (ti < truth.size() && static_cast<std::uint16_t>(truth[ti].seq) != sc) ti++;
      if (ti >= truth.size()) {
        unmatched++;
        ti = 0;
        continue;
      }
      const Truth& tr = truth[ti];
      if ((b.flags & (proto::nav_flags::kVelocitySigmaSaturated | proto::nav_flags::kPositionSigmaSaturated)) != 0 ||
          !std::isfinite(b.state.velocity) || !std::isfinite(b.state.position)) {
        skipped++;
        continue;
      }
      compared++;
      const double zv = std::fabs(b.state.velocity - tr.v) / (b.state.velocity_sigma + 0.5e-4);
      const double zp = std::fabs(b.state.position - tr.p) / (b.state.position_sigma + 0.5e-2);
      worst_v = std::max(worst_v, zv);
      worst_p = std::max(worst_p, zp);
      if (zv > max_z || zp > max_z) over++;
    }
  }
  const std::uint64_t samples = truth.size();
  measure("nav_sets", static_cast<double>(sets), "sets");
  measure("nav_sets_compared", static_cast<double>(compared), "sets");
  measure("nav_velocity_worst_z", worst_v, "");
  measure("nav_position_worst_z", worst_p, "");
  check(na.broken_sets() == 0, "no broken navigation set (" + std::to_string(na.broken_sets()) + ")");
  // The last block may be incomplete when the run ends.
  check(sets > 0 && sets == samples / every, "one navigation set per " + std::to_string(every) + " samples (" +
                                                 std::to_string(sets) + " for " + std::to_string(samples) + ")");
  check(bad_step == 0, "SampleCounter advances by " + std::to_string(every) + " per set (" +
                           std::to_string(bad_step) + " not)");
  check(unmatched == 0, "every set's SampleCounter is a sample on the bus (" + std::to_string(unmatched) + " not)");
  check(resets == 0, "no origin reset in this run");
  const double share = sets ? static_cast<double>(compared) / static_cast<double>(sets) : 0;
  check(share >= min_compared, "navigation sets compared: " + std::to_string(compared) + " of " +
                                   std::to_string(sets) + " (" + fmt(share) + " >= " + fmt(min_compared) + ")");
  check(compared > 0 && over == 0, "velocity and position within " + fmt(max_z) + " sigma (worst " + fmt(worst_v) +
                                       ", " + fmt(worst_p) + "; " + std::to_string(over) + " over)");
  return failures ? 1 : 0;
}

}  // namespace qfusion::hilcheck
