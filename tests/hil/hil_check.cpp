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
//   qfusion-hil-check nav --config CFG --truth T --capture C     (navigation frames within their sigma)
//   qfusion-hil-check alloc --file SNAPSHOTS --pid P [--allow NAME]  (no allocation in the steady state)
//   qfusion-hil-check latency-ratio --measurements M [--max-p50 R] [--max-p99 R]
//   qfusion-hil-check io-latency --config CFG --capture C --name NAME   (classical -> fused, by order)
//   qfusion-hil-check ratio --measurements M --of KEY --over KEY --name NAME [--max R]
#include <CLI/CLI.hpp>
#include <cstdint>
#include <string>
#include <vector>

#include "hil_check.hpp"

using namespace qfusion::hilcheck;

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
  h->add_option("--recovered", min_last, "of the last N shots, N-1 must be accepted and none refused but as ambiguous or prior-too-wide");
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
  double nav_max_z = 4.0, nav_min_compared = 0.5;
  auto* nv = app.add_subcommand("nav", "navigation frames against the truth, bounded by their own sigma");
  nv->add_option("--config", cfg)->required();
  nv->add_option("--truth", truth)->required();
  nv->add_option("--capture", capture)->required();
  nv->add_option("--max-z", nav_max_z)->capture_default_str();
  nv->add_option("--min-compared", nav_min_compared, "share of the sets compared")->capture_default_str();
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
  auto* il = app.add_subcommand("io-latency", "classical -> fused latency in a capture (qfusiond or the raw echo)");
  il->add_option("--config", cfg)->required();
  il->add_option("--capture", capture)->required();
  il->add_option("--name", name)->required();
  std::string num, den;
  double max_ratio = 0;
  auto* ra = app.add_subcommand("ratio", "one MEASURE value over another, optionally bounded");
  ra->add_option("--measurements", measurements)->required();
  ra->add_option("--of", num)->required();
  ra->add_option("--over", den)->required();
  ra->add_option("--name", name)->required();
  ra->add_option("--max", max_ratio, "assert ratio <= this (0: report only)");
  CLI11_PARSE(app, argc, argv);
  if (*il) return io_latency(cfg, capture, name);
  if (*ra) return ratio(measurements, num, den, name, max_ratio);
  if (*nv) return nav_check(cfg, truth, capture, nav_max_z, nav_min_compared);
  if (*fu) return fused_check(cfg, truth, capture, max_mean_z2, max_abs_z, min_fused_compared);
  if (*al) return alloc_check(alloc_file, pid, allow);
  if (*lr) return latency_ratio(measurements, echo_name, max_p50, max_p99);
  if (*n) return nominal(cfg, truth, capture, stats, min_accept, min_compared, max_fused_rms, max_bias_err, min_ratio);
  if (*s) return stats_check(stats, expects);
  if (*h) return health_check(cfg, capture, bit, min_last);
  if (*l) return latency(capture, req, rep, name);
  return same(ids, a, b);
}
