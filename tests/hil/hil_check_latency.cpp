// qfusion-hil-check latency and latency-ratio: request -> reply latency in a
// capture, and qfusiond's latency against the raw vcan echo.
#include <cstdint>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "hil_check.hpp"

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
