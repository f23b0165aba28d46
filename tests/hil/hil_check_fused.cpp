// qfusion-hil-check fused: the fused output against the truth, within its own sigma.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "hil_check.hpp"
#include "qfusion/protocol/can_codec.hpp"

namespace qfusion::hilcheck {

// The fused output of a run against the truth, each frame bounded by its own
// sigma. Fused frames are paired with the accepted classical frames of the
// capture in order (one fused frame per accepted sample, which is checked):
// robust to a daemon that answers sample K after sample K+1 is on the bus.
//
// Bounds (z = (fused - a_true) / sigma_fused, sigma as transmitted):
// the error is the bias-estimate error (slow, correlated over many samples)
// plus the white classical noise (independent per sample). For a consistent
// sigma, z ~ N(0, 1) per frame.
//  * mean(z^2) over the frames: whatever the correlation, the mean of
//    identically distributed z_i^2 is a convex combination of them, so its
//    tail is no heavier than that of a single chi^2(1) (the fully correlated
//    case); P(chi^2(1) > 10.83) = 1e-3, so --max-mean-z2 12 is a bound a
//    consistent filter exceeds less often than once in 1000 runs, while a
//    sigma 4x too small (mean z^2 ~ 16) fails.
//  * every frame |z| <= 6: P(|N(0,1)| > 6) = 2e-9 per frame, < 1e-5 over 4000
//    frames even if they were independent; one wrong output (a fault that
//    leaks into the fused value) fails it.
// Frames whose sigma is at the wire's saturation (4.095e-3 m/s^2, before the
// bias has converged) carry only a lower bound of sigma and are not compared;
// at least --min-compared of the frames must be.
int fused_check(const std::string& cfg_path, const std::string& truth_path, const std::string& cap_path,
                double max_mean_z2, double max_abs_z, double min_compared) {
  TruthInputs in;
  if (!load_truth_inputs(cfg_path, truth_path, cap_path, in)) return 2;
  const qfusion::config::DaemonConfig& cfg = in.cfg;
  const auto& ct = in.ct;
  const auto& cap = in.cap;
  const proto::FrameIds ids = cfg.can.ids;
  proto::Decoder dec(ids);
  std::vector<std::uint32_t> classical_seq;  // accepted classical samples, in bus order
  std::vector<hal::FusedOutput> fused;
  for (const auto& r : cap) {
    if (r.frame.id == ids.classical) {
      hal::InputEvent ev;
      if (dec.decode(r.frame, r.t, hal::TimeSource::Kernel, 0, ev) == proto::Reject::None)
        classical_seq.push_back(ev.classical.seq);
    } else if (r.frame.id == ids.fused) {
      hal::FusedOutput o;
      if (proto::decode_fused(r.frame, ids, o)) fused.push_back(o);
    }
  }
  check(fused.size() == classical_seq.size() && !fused.empty(),
        "one fused frame per accepted classical frame (" + std::to_string(fused.size()) + " fused, " +
            std::to_string(classical_seq.size()) + " classical)");
  const double sat = 4.095e-3;  // AccelSigma uint12 LSB 1e-6 saturates here
  std::uint64_t compared = 0, saturated = 0, nonfinite = 0, no_truth = 0, over = 0;
  double sum_z2 = 0, max_z = 0;
  std::uint32_t worst_seq = 0;
  for (std::size_t i = 0; i < std::min(fused.size(), classical_seq.size()); ++i) {
    const hal::FusedOutput& o = fused[i];
    const auto it = ct.find(classical_seq[i]);
    if (it == ct.end()) {
      no_truth++;
      continue;
    }
    if (!std::isfinite(o.accel) || !std::isfinite(o.accel_sigma) || o.accel_sigma <= 0) {
      nonfinite++;
      continue;
    }
    if (o.accel_sigma >= sat - 0.5e-6) {
      saturated++;
      continue;
    }
    const double z = (o.accel - it->second.a) / o.accel_sigma;
    compared++;
    sum_z2 += z * z;
    if (std::fabs(z) > max_abs_z) over++;
    if (std::fabs(z) > max_z) {
      max_z = std::fabs(z);
      worst_seq = classical_seq[i];
    }
  }
  const double mean_z2 = compared ? sum_z2 / static_cast<double>(compared) : 0;
  const double share = fused.empty() ? 0 : static_cast<double>(compared) / static_cast<double>(fused.size());
  measure("fused_vs_truth_compared", static_cast<double>(compared), "frames");
  measure("fused_vs_truth_sigma_saturated", static_cast<double>(saturated), "frames");
  measure("fused_vs_truth_mean_z2", mean_z2, "");
  measure("fused_vs_truth_max_abs_z", max_z, "");
  check(no_truth == 0 && nonfinite == 0, "every fused frame has a truth sample and a finite value (" +
                                             std::to_string(no_truth) + " without truth, " +
                                             std::to_string(nonfinite) + " not finite)");
  check(share >= min_compared, "fused frames compared with the truth: " + std::to_string(compared) + " of " +
                                   std::to_string(fused.size()) + " (" + fmt(share) + " >= " + fmt(min_compared) +
                                   ")");
  check(compared > 0 && mean_z2 <= max_mean_z2,
        "fused error within its own sigma: mean z^2 " + fmt(mean_z2) + " <= " + fmt(max_mean_z2));
  check(compared > 0 && over == 0, "every fused frame |z| <= " + fmt(max_abs_z) + " (max " + fmt(max_z) +
                                       " at sample " + std::to_string(worst_seq) + ", " + std::to_string(over) +
                                       " over)");
  return failures ? 1 : 0;
}

}  // namespace qfusion::hilcheck
