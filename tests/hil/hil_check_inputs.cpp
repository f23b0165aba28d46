// qfusion-hil-check: reading the bus capture, the stats file and the feeder's truth.
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "hil_check.hpp"

namespace qfusion::hilcheck {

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

}  // namespace qfusion::hilcheck
