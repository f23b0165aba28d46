// qfusion-hil-check's parts (see hil_check.cpp for the commands): the
// check / MEASURE printer, the input readers, and one function per check.
// Each check returns the program's exit code: 0 iff every check so far held,
// 2 when an input cannot be read.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "qfusion/config/daemon_config.hpp"
#include "qfusion/protocol/candump.hpp"

namespace qfusion::hilcheck {

namespace proto = qfusion::protocol;
namespace hal = qfusion::hal;

// Printing (hil_check_report.cpp): "check: ok|FAIL what" lines, counted in
// `failures`, and "MEASURE name value unit" lines.
extern int failures;
void check(bool ok, const std::string& what);
void measure(const std::string& name, double v, const char* unit);
std::string fmt(double v);
double median(std::vector<double> v);
double pct(std::vector<double> v, double p);
double rms(const std::vector<double>& v);

// Inputs (hil_check_inputs.cpp): the bus capture, the --stats file, and the
// feeder's truth.
bool load_capture(const std::string& path, std::vector<proto::CandumpRecord>& out);
std::map<std::string, double> load_stats(const std::string& path);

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
                std::map<std::uint32_t, ShotTruth>& s);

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
                       TruthInputs& in);

// The checks, one file each (hil_check_<name>.cpp).
int nominal(const std::string& cfg_path, const std::string& truth_path, const std::string& cap_path,
            const std::string& stats_path, double min_accept, double min_compared, double max_fused_rms,
            double max_bias_err, double min_fused_ratio);
int stats_check(const std::string& path, const std::vector<std::string>& expects);
int health_check(const std::string& cfg_path, const std::string& cap_path, unsigned bit, int min_last_accepted);
int latency(const std::string& cap_path, std::uint32_t req, std::uint32_t rep, const std::string& name);
int latency_ratio(const std::string& path, const std::string& echo, double max_p50, double max_p99);
int io_latency(const std::string& cfg_path, const std::string& cap_path, const std::string& name);
int ratio(const std::string& path, const std::string& num, const std::string& den, const std::string& name,
          double max);
int same(const std::string& ids_csv, const std::string& a, const std::string& b);
int fused_check(const std::string& cfg_path, const std::string& truth_path, const std::string& cap_path,
                double max_mean_z2, double max_abs_z, double min_compared);
int nav_check(const std::string& cfg_path, const std::string& truth_path, const std::string& cap_path, double max_z,
              double min_compared);
int alloc_check(const std::string& path, long pid, const std::vector<std::string>& allow);

}  // namespace qfusion::hilcheck
