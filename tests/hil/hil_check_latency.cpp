// qfusion-hil-check latency, latency-ratio and io-latency: request -> reply
// latency in a capture, qfusiond's latency against the raw vcan echo, and
// the classical -> fused latency of qfusiond or of the raw echo doing its I/O.
#include <cmath>
#include <cstdint>
#include <deque>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "hil_check.hpp"
#include "qfusion/protocol/can_codec.hpp"

namespace qfusion::hilcheck {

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

}  // namespace qfusion::hilcheck

namespace qfusion::hilcheck {

// Classical input -> fused output latency of whatever answers the classical
// frames in CAP (qfusiond or the raw echo, same method for both): the n-th
// fused frame answers the block of the n-th `decimation` samples, its
// latency is from the receive stamp of the frame that completed the block
// (nominal's rx_to_fused_tx pairing, by order: a late answer is still
// paired with its own block). Fused frames are counted by id only (the raw
// echo's carry no fused value).
int io_latency(const std::string& cfg_path, const std::string& cap_path, const std::string& name) {
  qfusion::config::DaemonConfig cfg;
  const auto cr = qfusion::config::load_config_file(cfg_path, cfg);
  if (!cr.ok) {
    check(false, "configuration " + cfg_path + ": " + cr.message());
    return 2;
  }
  std::vector<proto::CandumpRecord> cap;
  if (!load_capture(cap_path, cap)) return 2;
  const proto::FrameIds& ids = cfg.can.ids;
  proto::Decoder dec(ids, static_cast<std::int64_t>(std::llround(1e9 / cfg.engine.classical.rate_hz)));
  const std::size_t decim = static_cast<std::size_t>(cfg.output.decimation);
  std::deque<hal::TimeNs> unanswered;  // rx stamp per classical sample not answered yet
  std::vector<double> us;
  std::uint64_t samples = 0, fused = 0;
  for (const auto& r : cap) {
    if (r.frame.id == ids.classical || r.frame.id == ids.classical_batch) {
      hal::InputEvent evs[proto::kMaxFrameEvents];
      int count = 0;
      if (dec.decode(r.frame, r.t, hal::TimeSource::Kernel, 0, evs, count) != proto::Reject::None) continue;
      for (int i = 0; i < count; ++i) unanswered.push_back(r.t);
      samples += static_cast<std::uint64_t>(count);
    } else if (r.frame.id == ids.fused) {
      fused++;
      if (unanswered.size() < decim) continue;  // an answer before its block: the count check fails
      hal::TimeNs t_in = 0;
      for (std::size_t k = 0; k < decim; ++k) {
        t_in = unanswered.front();
        unanswered.pop_front();
      }
      us.push_back(static_cast<double>(r.t - t_in) * 1e-3);
    }
  }
  measure(name + "_median", median(us), "us");
  measure(name + "_p99", pct(us, 0.99), "us");
  measure(name + "_count", static_cast<double>(us.size()), "");
  check(samples > 0 && fused == samples / decim,
        name + ": one fused frame per " + std::to_string(decim) + " classical sample(s) (" + std::to_string(fused) +
            " for " + std::to_string(samples) + ")");
  return failures ? 1 : 0;
}

}  // namespace qfusion::hilcheck
