// qfusion-hil-check nominal: a nominal run against the truth (counts, fringe,
// fused error, bias convergence, latency) and its MEASURE lines. Classical
// input as classic frames or CAN FD batch frames (several samples each);
// with [output] decimation = N each fused frame answers N samples and is
// compared with the mean of their truth (the same boxcar the daemon applies).
#include <cmath>
#include <cstdint>
#include <deque>
#include <string>
#include <utility>
#include <vector>

#include "hil_check.hpp"
#include "qfusion/protocol/can_codec.hpp"

namespace qfusion::hilcheck {

int nominal(const std::string& cfg_path, const std::string& truth_path, const std::string& cap_path,
            const std::string& stats_path, double min_accept, double min_compared, double max_fused_rms,
            double max_bias_err, double min_fused_ratio) {
  TruthInputs in;
  if (!load_truth_inputs(cfg_path, truth_path, cap_path, in)) return 2;
  const qfusion::config::DaemonConfig& cfg = in.cfg;
  const auto& ct = in.ct;
  const auto& st = in.st;
  const auto& cap = in.cap;
  const proto::FrameIds ids = cfg.can.ids;
  const auto stats = load_stats(stats_path);

  const double rate = cfg.engine.classical.rate_hz;
  proto::Decoder dec(ids, static_cast<std::int64_t>(std::llround(1e9 / rate)));
  const std::size_t decim = static_cast<std::size_t>(cfg.output.decimation);
  proto::StatusAssembler sa(ids);
  bool have_c = false;
  std::uint32_t last_c = 0;
  // Classical frames not answered yet, oldest first: the n-th fused frame
  // answers the n-th classical frame (one each, checked below), also when
  // qfusiond falls behind and answers K after K+1 is on the bus.
  std::deque<std::pair<std::uint32_t, hal::TimeNs>> unanswered;
  bool have_r = false;
  std::uint32_t shot = 0;
  std::uint8_t last_counter = 0;
  std::vector<double> fused_err, fused_err_late, raw_err_late, lat_us;
  std::uint64_t n_classical = 0, n_input_frames = 0, n_fused = 0, sets = 0, accepted = 0, wrong = 0;
  std::uint64_t paired = 0;    // status sets paired with a truth shot
  std::uint64_t compared = 0;  // accepted shots whose fringe and branch were compared with the truth
  std::vector<double> bias_err;  // per status set, vs the classical truth bias at that time
  std::vector<double> bias_sig, bias_true;
  for (const auto& r : cap) {
    const proto::CanFrame& f = r.frame;
    if (f.id == ids.classical || f.id == ids.classical_batch) {
      hal::InputEvent evs[proto::kMaxFrameEvents];
      int count = 0;
      if (dec.decode(f, r.t, hal::TimeSource::Kernel, 0, evs, count) == proto::Reject::None) {
        // Every sample of a batch frame arrives with the frame: latency is
        // measured from the frame's rx stamp (what the daemon can answer).
        for (int i = 0; i < count; ++i) {
          have_c = true;
          last_c = evs[i].classical.seq;
          unanswered.emplace_back(evs[i].classical.seq, r.t);
          n_classical++;
        }
        n_input_frames++;
      }
    } else if (f.id == ids.readout[0]) {
      const std::uint8_t c = f.data[5];
      if (!have_r) {
        shot = c;
        have_r = true;
      } else {
        shot += static_cast<std::uint8_t>(c - last_counter);
      }
      last_counter = c;
    } else if (f.id == ids.fused) {
      hal::FusedOutput o;
      if (!proto::decode_fused(f, ids, o) || !have_c) continue;
      n_fused++;
      if (unanswered.size() < decim) continue;  // more fused frames than blocks: the count check fails
      // The block this frame answers: the next `decim` samples; truth and
      // raw sensor averaged over it like the fused output.
      double a_true = 0, raw = 0;
      std::size_t found = 0;
      std::uint32_t c_seq = 0;
      hal::TimeNs c_t = 0;
      for (std::size_t k = 0; k < decim; ++k) {
        c_seq = unanswered.front().first;
        c_t = unanswered.front().second;
        unanswered.pop_front();
        auto it = ct.find(c_seq);
        if (it == ct.end()) continue;
        found++;
        a_true += it->second.a;
        raw += it->second.accel;
      }
      lat_us.push_back(static_cast<double>(r.t - c_t) * 1e-3);
      if (found != decim) continue;
      a_true /= static_cast<double>(decim);
      raw /= static_cast<double>(decim);
      const double e = o.accel - a_true;
      fused_err.push_back(e);
      const double t_rel = static_cast<double>(c_seq) / rate;
      if (t_rel > cfg.sim.duration_s / 2) {
        fused_err_late.push_back(e);
        raw_err_late.push_back(raw - a_true);
      }
    } else if (f.id == ids.status) {
      proto::StatusReadback sr;
      if (!sa.push(f, sr)) continue;
      sets++;
      auto sit = st.find(shot);
      if (sit != st.end()) paired++;
      if (sr.decision == hal::ShotDecision::Accepted) {
        accepted++;
        if (sit != st.end()) {
          compared++;
          if (sit->second.n != sr.fringe || sit->second.branch != sr.branch) wrong++;
        }
      }
      auto cit = ct.find(last_c);
      if (cit != ct.end()) {
        bias_err.push_back(sr.bias - cit->second.bias);
        bias_true.push_back(cit->second.bias);
        bias_sig.push_back(sr.bias_sigma);
      }
    }
  }
  std::uint64_t sent_c = 0;
  for (const auto& [k, v] : ct) sent_c += v.sent ? 1 : 0;
  const double accept_ratio = st.empty() ? 0 : static_cast<double>(accepted) / static_cast<double>(st.size());
  const double rms_all = rms(fused_err), rms_late = rms(fused_err_late), raw_late = rms(raw_err_late);
  measure("classical_samples_seen", static_cast<double>(n_classical), "samples");
  measure("classical_frames_seen", static_cast<double>(n_input_frames), "frames");
  measure("fused_frames", static_cast<double>(n_fused), "frames");
  measure("status_sets", static_cast<double>(sets), "sets");
  measure("shots_accepted_ratio", accept_ratio, "");
  measure("fused_rms_error", rms_all, "m/s^2");
  measure("fused_rms_error_second_half", rms_late, "m/s^2");
  measure("raw_classical_rms_error_second_half", raw_late, "m/s^2");
  if (!bias_err.empty()) {
    measure("bias_error_first_shot", bias_err.front(), "m/s^2");
    measure("bias_error_last_shot", bias_err.back(), "m/s^2");
    measure("bias_true_last_shot", bias_true.back(), "m/s^2");
    measure("bias_sigma_first_shot", bias_sig.front(), "m/s^2");
    measure("bias_sigma_last_shot", bias_sig.back(), "m/s^2");
  }
  measure("rx_to_fused_tx_latency_median", median(lat_us), "us");
  measure("rx_to_fused_tx_latency_p99", pct(lat_us, 0.99), "us");
  if (stats.count("cpu_s") && stats.count("wall_s") && stats.at("wall_s") > 0) {
    measure("qfusiond_cpu_percent_at_" + std::to_string(static_cast<int>(std::lround(rate))) + "Hz",
            100.0 * stats.at("cpu_s") / stats.at("wall_s"), "%");
  }
  if (stats.count("maxrss_kb")) measure("qfusiond_maxrss", stats.at("maxrss_kb"), "KiB");
  if (stats.count("latency_median_us")) measure("qfusiond_internal_latency_median", stats.at("latency_median_us"), "us");

  check(n_classical == sent_c, "every classical sample sent was captured (" + std::to_string(n_classical) + " of " +
                                   std::to_string(sent_c) + ")");
  check(n_fused == n_classical / decim, "one fused frame per " + std::to_string(decim) + " classical sample(s) (" +
                                            std::to_string(n_fused) + " for " + std::to_string(n_classical) + ")");
  check(sets == st.size(), "one status set per shot (" + std::to_string(sets) + " of " + std::to_string(st.size()) + ")");
  check(accept_ratio >= min_accept, "shots accepted " + fmt(accept_ratio) + " >= " + fmt(min_accept));
  check(wrong == 0, "no accepted shot with a wrong fringe (" + std::to_string(wrong) + " of " +
                        std::to_string(compared) + " compared)");
  // Not vacuous: most of the scenario's shots must be paired with their
  // truth, and every accepted one compared (none skipped for want of a pair).
  const double paired_ratio = st.empty() ? 0 : static_cast<double>(paired) / static_cast<double>(st.size());
  measure("shots_paired_with_truth_ratio", paired_ratio, "");
  measure("shots_fringe_compared", static_cast<double>(compared), "shots");
  check(paired_ratio >= min_compared, "status sets paired with a truth shot: " + std::to_string(paired) + " of " +
                                          std::to_string(st.size()) + " shots (" + fmt(paired_ratio) + " >= " +
                                          fmt(min_compared) + ")");
  check(compared == accepted && compared > 0, "fringe compared with the truth for every accepted shot (" +
                                                  std::to_string(compared) + " of " + std::to_string(accepted) + ")");
  check(rms_late <= max_fused_rms, "fused rms error (second half) " + fmt(rms_late) + " <= " + fmt(max_fused_rms));
  check(rms_late * min_fused_ratio <= raw_late,
        "fused error " + fmt(rms_late) + " at least " + fmt(min_fused_ratio) + "x below the raw classical " + fmt(raw_late));
  check(!bias_err.empty() && std::fabs(bias_err.back()) <= max_bias_err,
        "bias converged: |error| at the last shot " + fmt(bias_err.empty() ? 1e9 : bias_err.back()) + " <= " + fmt(max_bias_err));
  // The engine starts from b = 0: its initial error is the whole true bias.
  check(!bias_err.empty() && std::fabs(bias_err.back()) < 0.1 * std::fabs(bias_true.back()),
        "bias learned: |error| at the last shot below 10% of the true bias " +
            fmt(bias_true.empty() ? 0 : bias_true.back()));
  check(bias_sig.size() >= 2 && bias_sig.back() < bias_sig.front(),
        "bias sigma shrinks: " + fmt(bias_sig.empty() ? 0 : bias_sig.front()) + " -> " +
            fmt(bias_sig.empty() ? 0 : bias_sig.back()));
  check(stats.count("socket_drops") && stats.at("socket_drops") == 0, "no socket drops in the nominal run");
  return failures ? 1 : 0;
}

}  // namespace qfusion::hilcheck
