// qfusion-hil-check: the assertions of the HIL tests (runs inside the VM, on
// files the test wrote: the feeder's truth, a candump -L capture of vcan0,
// qfusiond's --stats file). Prints "MEASURE name value" lines (collected by
// scripts/hil/run.sh), "check: ..." lines, and exits 0 iff every check held.
//
//   qfusion-hil-check nominal --config CFG --truth T --capture C --stats S [limits]
//   qfusion-hil-check stats S --expect KEY>=N ... [--expect KEY==N] [--expect KEY>N]
//   qfusion-hil-check health --config CFG --capture C --flag BIT   (some status set has it)
//   qfusion-hil-check latency --capture C --request ID --reply ID --name NAME
//   qfusion-hil-check same --ids ID,ID A.log B.log   (same id#data sequence)
//   qfusion-hil-check fused --config CFG --truth T --capture C   (fused output within its sigma)
//   qfusion-hil-check alloc --file SNAPSHOTS --pid P [--allow NAME]  (no allocation in the steady state)
//   qfusion-hil-check latency-ratio --measurements M [--max-p50 R] [--max-p99 R]
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <cstdio>
#include <deque>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "qfusion/config/daemon_config.hpp"
#include "qfusion/protocol/can_codec.hpp"
#include "qfusion/protocol/candump.hpp"

namespace proto = qfusion::protocol;
namespace hal = qfusion::hal;

namespace {

int failures = 0;

void check(bool ok, const std::string& what) {
  std::printf("check: %s %s\n", ok ? "ok  " : "FAIL", what.c_str());
  if (!ok) failures++;
}

void measure(const std::string& name, double v, const char* unit) {
  std::printf("MEASURE %s %.6g %s\n", name.c_str(), v, unit);
}

std::string fmt(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

bool load_capture(const std::string& path, std::vector<proto::CandumpRecord>& out) {
  proto::CandumpLog log;
  std::string err;
  if (!proto::read_candump_file(path, log, err)) {
    std::fprintf(stderr, "hil-check: %s: %s\n", path.c_str(), err.c_str());
    return false;
  }
  out = std::move(log.records);
  return true;
}

std::map<std::string, double> load_stats(const std::string& path) {
  std::map<std::string, double> m;
  std::ifstream f(path);
  std::string k;
  double v;
  std::string line;
  while (std::getline(f, line)) {
    std::istringstream is(line);
    if (is >> k >> v) m[k] = v;
  }
  return m;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}
double pct(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
}
double rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return v.empty() ? 0 : std::sqrt(s / static_cast<double>(v.size()));
}

struct ClassicalTruth {
  double a = 0, bias = 0, accel = 0;
  bool sent = true;
};
struct ShotTruth {
  double a_eff = 0;
  int branch = 0, n = 0;
  bool edge = true, readout = true;
};

bool load_truth(const std::string& path, std::map<std::uint32_t, ClassicalTruth>& c,
                std::map<std::uint32_t, ShotTruth>& s) {
  std::ifstream f(path);
  if (!f) return false;
  std::string line;
  while (std::getline(f, line)) {
    std::istringstream is(line);
    std::string tag;
    is >> tag;
    if (tag == "c") {
      std::uint32_t seq;
      long long t;
      ClassicalTruth ct;
      int sent = 1;
      is >> seq >> t >> ct.a >> ct.bias >> ct.accel >> sent;
      ct.sent = sent != 0;
      c[seq] = ct;
    } else if (tag == "s") {
      std::uint32_t seq;
      long long t;
      ShotTruth st;
      int e = 1, r = 1;
      is >> seq >> t >> st.a_eff >> st.branch >> st.n >> e >> r;
      st.edge = e != 0;
      st.readout = r != 0;
      s[seq] = st;
    }
  }
  return true;
}

// ---------------------------------------------------------------------------
// What a comparison with the truth reads: the daemon's configuration, the
// scenario's truth and the bus capture. False, with a message, when one of
// them cannot be read.
struct TruthInputs {
  qfusion::config::DaemonConfig cfg;
  std::map<std::uint32_t, ClassicalTruth> ct;
  std::map<std::uint32_t, ShotTruth> st;
  std::vector<proto::CandumpRecord> cap;
};

bool load_truth_inputs(const std::string& cfg_path, const std::string& truth_path, const std::string& cap_path,
                       TruthInputs& in) {
  const auto cr = qfusion::config::load_config_file(cfg_path, in.cfg);
  if (!cr.ok) {
    std::fprintf(stderr, "hil-check: %s", cr.message().c_str());
    return false;
  }
  if (!load_truth(truth_path, in.ct, in.st)) {
    std::fprintf(stderr, "hil-check: cannot read %s\n", truth_path.c_str());
    return false;
  }
  return load_capture(cap_path, in.cap);
}

// ---------------------------------------------------------------------------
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

  proto::Decoder dec(ids);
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
  std::uint64_t n_classical = 0, n_fused = 0, sets = 0, accepted = 0, wrong = 0;
  std::uint64_t paired = 0;    // status sets paired with a truth shot
  std::uint64_t compared = 0;  // accepted shots whose fringe and branch were compared with the truth
  std::vector<double> bias_err;  // per status set, vs the classical truth bias at that time
  std::vector<double> bias_sig, bias_true;
  for (const auto& r : cap) {
    const proto::CanFrame& f = r.frame;
    if (f.id == ids.classical) {
      hal::InputEvent ev;
      if (dec.decode(f, r.t, hal::TimeSource::Kernel, 0, ev) == proto::Reject::None) {
        have_c = true;
        last_c = ev.classical.seq;
        unanswered.emplace_back(ev.classical.seq, r.t);
        n_classical++;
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
      if (unanswered.empty()) continue;  // more fused than classical frames: the count check fails
      const auto [c_seq, c_t] = unanswered.front();
      unanswered.pop_front();
      lat_us.push_back(static_cast<double>(r.t - c_t) * 1e-3);
      auto it = ct.find(c_seq);
      if (it == ct.end()) continue;
      const double e = o.accel - it->second.a;
      fused_err.push_back(e);
      const double t_rel = static_cast<double>(c_seq) / cfg.engine.classical.rate_hz;
      if (t_rel > cfg.sim.duration_s / 2) {
        fused_err_late.push_back(e);
        raw_err_late.push_back(it->second.accel - it->second.a);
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
  measure("classical_frames_seen", static_cast<double>(n_classical), "frames");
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
    measure("qfusiond_cpu_percent_at_200Hz", 100.0 * stats.at("cpu_s") / stats.at("wall_s"), "%");
  }
  if (stats.count("maxrss_kb")) measure("qfusiond_maxrss", stats.at("maxrss_kb"), "KiB");
  if (stats.count("latency_median_us")) measure("qfusiond_internal_latency_median", stats.at("latency_median_us"), "us");

  check(n_classical == sent_c, "every classical frame sent was captured (" + std::to_string(n_classical) + " of " +
                                   std::to_string(sent_c) + ")");
  check(n_fused == n_classical, "one fused frame per classical frame (" + std::to_string(n_fused) + ")");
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

bool parse_expect(const std::string& e, std::string& key, std::string& op, double& v) {
  for (const char* o : {">=", "<=", "==", ">", "<"}) {
    const auto p = e.find(o);
    if (p != std::string::npos) {
      key = e.substr(0, p);
      op = o;
      v = std::stod(e.substr(p + std::string(o).size()));
      return true;
    }
  }
  return false;
}

int stats_check(const std::string& path, const std::vector<std::string>& expects) {
  const auto stats = load_stats(path);
  if (stats.empty()) {
    std::fprintf(stderr, "hil-check: no stats in %s\n", path.c_str());
    return 2;
  }
  for (const auto& e : expects) {
    std::string key, op;
    double v = 0;
    if (!parse_expect(e, key, op, v)) {
      std::fprintf(stderr, "hil-check: bad --expect %s\n", e.c_str());
      return 2;
    }
    auto it = stats.find(key);
    const bool have = it != stats.end();
    const double x = have ? it->second : std::nan("");
    bool ok = have;
    if (have) {
      if (op == ">=") ok = x >= v;
      else if (op == "<=") ok = x <= v;
      else if (op == "==") ok = x == v;
      else if (op == ">") ok = x > v;
      else ok = x < v;
    }
    check(ok, key + " = " + (have ? fmt(x) : std::string("missing")) + ", expected " + op + " " + fmt(v));
  }
  return failures ? 1 : 0;
}

int health_check(const std::string& cfg_path, const std::string& cap_path, unsigned bit, int min_last_accepted) {
  qfusion::config::DaemonConfig cfg;
  if (!qfusion::config::load_config_file(cfg_path, cfg).ok) return 2;
  std::vector<proto::CandumpRecord> cap;
  if (!load_capture(cap_path, cap)) return 2;
  proto::StatusAssembler sa(cfg.can.ids);
  std::uint64_t sets = 0, with_flag = 0;
  std::vector<bool> acc;
  for (const auto& r : cap) {
    proto::StatusReadback sr;
    if (r.frame.id == cfg.can.ids.status && sa.push(r.frame, sr)) {
      sets++;
      if (sr.health_flags & (1u << bit)) with_flag++;
      acc.push_back(sr.decision == hal::ShotDecision::Accepted);
    }
  }
  check(with_flag > 0, "health bit " + std::to_string(bit) + " set in " + std::to_string(with_flag) + " of " +
                           std::to_string(sets) + " status sets");
  if (min_last_accepted > 0) {
    int tail = 0;
    for (auto it = acc.rbegin(); it != acc.rend() && *it; ++it) tail++;
    check(tail >= min_last_accepted, "recovered: the last " + std::to_string(tail) + " shots accepted (>= " +
                                         std::to_string(min_last_accepted) + ")");
  }
  return failures ? 1 : 0;
}

int latency(const std::string& cap_path, std::uint32_t req, std::uint32_t rep, const std::string& name) {
  std::vector<proto::CandumpRecord> cap;
  if (!load_capture(cap_path, cap)) return 2;
  std::vector<double> us;
  bool pending = false;
  hal::TimeNs t_req = 0;
  for (const auto& r : cap) {
    if (r.frame.id == req) {
      pending = true;
      t_req = r.t;
    } else if (r.frame.id == rep && pending) {
      us.push_back(static_cast<double>(r.t - t_req) * 1e-3);
      pending = false;
    }
  }
  measure(name + "_median", median(us), "us");
  measure(name + "_p99", pct(us, 0.99), "us");
  measure(name + "_count", static_cast<double>(us.size()), "");
  check(!us.empty(), name + ": request/reply pairs found (" + std::to_string(us.size()) + ")");
  return failures ? 1 : 0;
}

int same(const std::string& ids_csv, const std::string& a, const std::string& b) {
  std::vector<std::uint32_t> ids;
  std::stringstream ss(ids_csv);
  std::string tok;
  while (std::getline(ss, tok, ',')) ids.push_back(static_cast<std::uint32_t>(std::stoul(tok, nullptr, 0)));
  auto keep = [&](const proto::CandumpRecord& r) {
    return std::find(ids.begin(), ids.end(), r.frame.id) != ids.end();
  };
  std::vector<proto::CandumpRecord> A, B;
  if (!load_capture(a, A) || !load_capture(b, B)) return 2;
  std::vector<proto::CanFrame> fa, fb;
  for (auto& r : A)
    if (keep(r)) fa.push_back(r.frame);
  for (auto& r : B)
    if (keep(r)) fb.push_back(r.frame);
  std::size_t first_diff = std::min(fa.size(), fb.size());
  for (std::size_t i = 0; i < std::min(fa.size(), fb.size()); ++i) {
    const auto& x = fa[i];
    const auto& y = fb[i];
    if (x.id != y.id || x.dlc != y.dlc || std::memcmp(x.data, y.data, 8) != 0) {
      first_diff = i;
      break;
    }
  }
  const bool ok = fa.size() == fb.size() && first_diff == fa.size() && !fa.empty();
  measure("replay_frames_compared", static_cast<double>(fa.size()), "frames");
  check(ok, "bit-identical output frames: " + std::to_string(fa.size()) + " vs " + std::to_string(fb.size()) +
                (first_diff < std::min(fa.size(), fb.size()) ? ", first difference at frame " + std::to_string(first_diff)
                                                              : std::string()));
  return failures ? 1 : 0;
}

// ---------------------------------------------------------------------------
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

// ---------------------------------------------------------------------------
// The allocation counter's snapshots (tests/hil/alloc_count.cpp): the first
// and the last snapshot of FILE, per thread. The loop thread (tid == pid)
// and every thread not named in --allow must not have allocated in between.
// Not vacuous: the counter must have seen the daemon's start-up allocations
// on the loop thread (it was really preloaded), and both snapshots must exist.
int alloc_check(const std::string& path, long pid, const std::vector<std::string>& allow) {
  struct Thread {
    std::string name;
    std::uint64_t first = 0, last = 0;
    bool in_first = false;
  };
  std::map<long, Thread> th;
  std::ifstream f(path);
  std::string line;
  int snapshots = 0, complete = 0;
  std::map<long, std::pair<std::string, std::uint64_t>> cur;
  bool first_done = false;
  while (std::getline(f, line)) {
    std::istringstream is(line);
    std::string tag;
    is >> tag;
    if (tag == "snapshot") {
      snapshots++;
      cur.clear();
    } else if (tag == "thread") {
      long tid = 0;
      std::string name;
      std::uint64_t n = 0;
      if (is >> tid >> name >> n) cur[tid] = {name, n};
    } else if (tag == "end") {
      complete++;
      for (const auto& [tid, v] : cur) {
        Thread& t = th[tid];
        if (v.first != "?") t.name = v.first;  // an exited thread shows "?"
        if (!first_done) {
          t.first = v.second;
          t.in_first = true;
        }
        t.last = v.second;
      }
      first_done = true;
    }
  }
  check(snapshots >= 2 && complete == snapshots, "allocation snapshots: " + std::to_string(complete) + " complete of " +
                                                     std::to_string(snapshots) + " (>= 2)");
  const auto main_it = th.find(pid);
  check(main_it != th.end() && main_it->second.in_first && main_it->second.first > 0,
        "the counter saw the loop thread's start-up allocations (" +
            std::to_string(main_it == th.end() ? 0 : main_it->second.first) + ")");
  for (const auto& [tid, t] : th) {
    const std::uint64_t d = t.last - t.first;
    const bool is_loop = tid == pid;
    const std::string who = (is_loop ? std::string("loop thread ") : std::string("thread ")) + t.name + " (" +
                            std::to_string(tid) + ")";
    measure("steady_state_allocations_" + (is_loop ? std::string("loop") : t.name), static_cast<double>(d), "calls");
    const bool allowed = !is_loop && std::find(allow.begin(), allow.end(), t.name) != allow.end();
    if (allowed) {
      std::printf("check: note %s: %llu allocations in the steady state (allowed: not the loop)\n", who.c_str(),
                  static_cast<unsigned long long>(d));
    } else {
      check(d == 0, who + ": " + std::to_string(d) + " allocations between the snapshots (" +
                        std::to_string(t.first) + " -> " + std::to_string(t.last) + "), expected 0");
    }
  }
  return failures ? 1 : 0;
}

// ---------------------------------------------------------------------------
// qfusiond's rx -> fused tx latency against the raw vcan echo of the same boot
// (both from candump stamps: MEASURE lines in FILE; ECHO names the echo's).
int latency_ratio(const std::string& path, const std::string& echo, double max_p50, double max_p99) {
  std::map<std::string, double> m;
  std::ifstream f(path);
  std::string line;
  while (std::getline(f, line)) {
    std::istringstream is(line);
    std::string tag, k;
    double v = 0;
    if (is >> tag >> k >> v && tag == "MEASURE") m[k] = v;
  }
  auto get = [&](const char* k) { return m.count(k) ? m.at(k) : 0.0; };
  const double q50 = get("rx_to_fused_tx_latency_median"), q99 = get("rx_to_fused_tx_latency_p99");
  const double e50 = get((echo + "_median").c_str()), e99 = get((echo + "_p99").c_str());
  const bool have = q50 > 0 && q99 > 0 && e50 > 0 && e99 > 0;
  check(have, "latencies of qfusiond and of the raw vcan echo (" + echo + ") measured in this boot");
  if (!have) return 1;
  measure("latency_ratio_p50_qfusiond_over_vcan_echo", q50 / e50, "");
  measure("latency_ratio_p99_qfusiond_over_vcan_echo", q99 / e99, "");
  check(q50 / e50 <= max_p50, "added latency, p50: qfusiond " + fmt(q50) + " us / echo " + fmt(e50) + " us = " +
                                  fmt(q50 / e50) + " <= " + fmt(max_p50));
  check(q99 / e99 <= max_p99, "added latency, p99: qfusiond " + fmt(q99) + " us / echo " + fmt(e99) + " us = " +
                                  fmt(q99 / e99) + " <= " + fmt(max_p99));
  return failures ? 1 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"qfusion-hil-check: HIL assertions"};
  app.require_subcommand(1);
  std::string cfg, truth, capture, stats, name = "latency", ids = "0x200,0x210", a, b;
  double min_accept = 0.8, min_compared = 0.9, max_fused_rms = 3e-3, max_bias_err = 1.5e-3, min_ratio = 5.0;
  std::vector<std::string> expects;
  unsigned bit = 0;
  int min_last = 0;
  std::uint32_t req = 0, rep = 0;
  auto* n = app.add_subcommand("nominal", "nominal run against the truth");
  n->add_option("--config", cfg)->required();
  n->add_option("--truth", truth)->required();
  n->add_option("--capture", capture)->required();
  n->add_option("--stats", stats)->required();
  n->add_option("--min-accepted", min_accept);
  n->add_option("--min-paired", min_compared, "share of the shots that must be paired with their truth");
  n->add_option("--max-fused-rms", max_fused_rms);
  n->add_option("--max-bias-error", max_bias_err);
  n->add_option("--min-ratio", min_ratio);
  auto* s = app.add_subcommand("stats", "expectations on a stats file");
  s->add_option("file", stats)->required();
  s->add_option("--expect", expects)->required();
  auto* h = app.add_subcommand("health", "a health flag seen in the status sets");
  h->add_option("--config", cfg)->required();
  h->add_option("--capture", capture)->required();
  h->add_option("--flag", bit)->required();
  h->add_option("--recovered", min_last, "the last N shots must be accepted");
  auto* l = app.add_subcommand("latency", "request -> reply latency in a capture");
  l->add_option("--capture", capture)->required();
  l->add_option("--request", req)->required();
  l->add_option("--reply", rep)->required();
  l->add_option("--name", name);
  auto* sm = app.add_subcommand("same", "two logs carry the same frames");
  sm->add_option("--ids", ids);
  sm->add_option("a", a)->required();
  sm->add_option("b", b)->required();
  double max_mean_z2 = 12.0, max_abs_z = 6.0, min_fused_compared = 0.5;
  auto* fu = app.add_subcommand("fused", "fused output against the truth, bounded by its own sigma");
  fu->add_option("--config", cfg)->required();
  fu->add_option("--truth", truth)->required();
  fu->add_option("--capture", capture)->required();
  fu->add_option("--max-mean-z2", max_mean_z2)->capture_default_str();
  fu->add_option("--max-abs-z", max_abs_z)->capture_default_str();
  fu->add_option("--min-compared", min_fused_compared, "share of the fused frames compared")->capture_default_str();
  std::string alloc_file;
  long pid = 0;
  std::vector<std::string> allow;
  auto* al = app.add_subcommand("alloc", "no allocation between the first and last counter snapshot");
  al->add_option("--file", alloc_file)->required();
  al->add_option("--pid", pid, "the daemon's pid (= its loop thread's tid)")->required();
  al->add_option("--allow", allow, "thread name allowed to allocate (not the loop)");
  std::string measurements;
  double max_p50 = 2.5, max_p99 = 4.0;
  auto* lr = app.add_subcommand("latency-ratio", "qfusiond's latency against the raw vcan echo");
  lr->add_option("--measurements", measurements)->required();
  std::string echo_name = "vcan_echo_latency";
  lr->add_option("--echo", echo_name, "name of the echo's latency MEASURE lines")->capture_default_str();
  lr->add_option("--max-p50", max_p50)->capture_default_str();
  lr->add_option("--max-p99", max_p99)->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  if (*fu) return fused_check(cfg, truth, capture, max_mean_z2, max_abs_z, min_fused_compared);
  if (*al) return alloc_check(alloc_file, pid, allow);
  if (*lr) return latency_ratio(measurements, echo_name, max_p50, max_p99);
  if (*n) return nominal(cfg, truth, capture, stats, min_accept, min_compared, max_fused_rms, max_bias_err, min_ratio);
  if (*s) return stats_check(stats, expects);
  if (*h) return health_check(cfg, capture, bit, min_last);
  if (*l) return latency(capture, req, rep, name);
  return same(ids, a, b);
}
