// qfusion-sim sweep --config FILE --vary KEY=v1,v2,... [--vary ...] [--runs N]
//   [--duration S] [--seed N] [--threads N] [--bin S] [--at t1,t2,...]
//   [--json OUT.json] [--csv OUT.csv] [--shard K/N --shard-file OUT.shard]
//
// A Monte Carlo campaign per grid point of the scenario file with the keys
// set (docs/simulation.md "Sweeps", docs/montecarlo-schema.md); every point
// runs the same seeds (common random numbers). With --shard, only shard K's
// block of points runs and goes to a shard file for qfusion-sim merge.
#include <unistd.h>

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "cmd_sweep.hpp"
#include "progress.hpp"
#include "qfusion/sim/json_writer.hpp"
#include "qfusion/sim/shard_file.hpp"
#include "qfusion/sim/sweep.hpp"
#include "sweep_scenario.hpp"

namespace qfusion::sim::app {

namespace {

struct SweepArgs {
  std::string config;
  std::vector<std::string> vary;
  std::uint64_t runs = 100;
  double duration = 0.0;  // 0: the file's sim.duration_s
  std::uint64_t seed = 0;  // 0: the file's sim.seed
  unsigned threads = 0;
  double bin = 1.0;
  std::vector<double> at;
  std::string json;
  std::string csv;
  std::string shard;
  std::string shard_file;
  bool progress = false;
  bool quiet = false;
};

int usage(const std::string& msg) {
  std::fprintf(stderr, "qfusion-sim sweep: %s\n", msg.c_str());
  return 2;
}

bool write_text(const std::string& path, const std::string& text) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) return false;
  const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  return std::fclose(f) == 0 && ok;
}

// "KEY=v1,v2,..." -> the key and its values (no empty value, no repeats).
bool parse_vary(const std::string& s, SweepKey& out, std::string& error) {
  const std::size_t eq = s.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == s.size()) {
    error = cat({"--vary must be KEY=v1,v2,... (got '", s, "')"});
    return false;
  }
  out.key = s.substr(0, eq);
  std::size_t i = eq + 1;
  for (;;) {
    const std::size_t c = s.find(',', i);
    const std::string v = s.substr(i, c == std::string::npos ? std::string::npos : c - i);
    if (v.empty() || v.find(' ') != std::string::npos) {
      error = cat({"--vary ", out.key, ": empty value or a value with a space in '", s, "'"});
      return false;
    }
    for (const std::string& w : out.values) {
      if (w == v) {
        error = cat({"--vary ", out.key, ": value ", v, " given twice"});
        return false;
      }
    }
    out.values.push_back(v);
    if (c == std::string::npos) break;
    i = c + 1;
  }
  return true;
}

int run_sweep(const SweepArgs& a) {
  std::string err;
  std::uint64_t k = 0, n = 1;
  const bool sharded = !a.shard.empty();
  if (sharded) {
    if (!parse_shard_spec(a.shard, k, n, err)) return usage(err);
    if (a.shard_file.empty()) return usage("--shard needs --shard-file (the shard's output)");
    if (!a.json.empty() || !a.csv.empty()) return usage("--shard writes --shard-file; --json/--csv come from merge");
  } else {
    if (!a.shard_file.empty()) return usage("--shard-file needs --shard K/N");
    if (a.json.empty() && a.csv.empty()) return usage("nothing to write: give --json and/or --csv");
  }
  SweepPlan plan;
  plan.config = a.config;
  plan.runs = a.runs;
  plan.bin_s = a.bin;
  for (const std::string& v : a.vary) {
    SweepKey key;
    if (!parse_vary(v, key, err)) return usage(err);
    for (const SweepKey& other : plan.keys) {
      if (other.key == key.key) return usage(cat({"--vary ", key.key, " given twice"}));
    }
    plan.keys.push_back(key);
  }
  // A grid far past any cluster's budget is a typo; it also keeps the
  // point count and shard_range's products in range on 32-bit size_t.
  constexpr std::uint64_t kMaxPoints = 100000;
  std::uint64_t grid = 1;
  for (const SweepKey& key : plan.keys) {
    grid *= key.values.size();
    if (grid > kMaxPoints) return usage("the grid has more than 100000 points");
  }
  std::vector<std::string> overrides;
  if (a.duration > 0.0) {
    std::string d = "sim.duration_s=";
    append_number(d, a.duration);
    overrides.push_back(d);
  }
  if (a.seed > 0) overrides.push_back(cat({"sim.seed=", std::to_string(a.seed)}));
  SweepScenario scen;
  if (!scen.load(a.config, overrides, err)) return usage(err);
  plan.config_text = scen.text();
  plan.duration_s = scen.duration_s();
  plan.seed = scen.seed();
  plan.at_s = a.at;
  if (plan.at_s.empty()) plan.at_s = {plan.duration_s / 4.0, plan.duration_s / 2.0, plan.duration_s};

  // Every point is checked before any runs (in every shard alike); the
  // shard's own are kept.
  const std::size_t points = plan.points();
  const ShardRange range = shard_range(points, k, n);
  std::vector<CaseConfig> cases;
  for (std::size_t p = 0; p < points; ++p) {
    CaseConfig c;
    if (!scen.make_case(plan, p, c, err)) return usage(err);
    const double dur = c.scenario.duration_s;
    if (!(plan.bin_s >= 1e-3 && plan.bin_s <= dur)) return usage("--bin must be in [0.001 s, duration]");
    for (double t : plan.at_s) {
      const double bins = static_cast<double>(static_cast<std::uint64_t>(dur / plan.bin_s + 1e-9));
      const double kb = t / plan.bin_s;
      if (!(kb >= 0.5 && kb < bins + 0.5)) {
        std::string ts, ds, bs;
        append_number(ts, t);
        append_number(ds, dur);
        append_number(bs, plan.bin_s);
        return usage(cat({"--at ", ts, " s is not within the duration (", ds, " s, first bin end ", bs,
                          " s) of point ", c.label}));
      }
    }
    if (p >= range.first && p < range.last) cases.push_back(std::move(c));
  }

  const std::uint64_t total = (range.last - range.first) * plan.runs;
  ProgressLine bar(a.progress || (!a.quiet && isatty(STDERR_FILENO) != 0), "qfusion-sim sweep", "runs");
  std::vector<PointResult> results;
  for (std::uint64_t p = range.first; p < range.last; ++p) {
    CampaignOptions opt;
    opt.runs = plan.runs;
    opt.threads = a.threads;
    opt.bin_s = plan.bin_s;
    opt.checkpoints_s = plan.at_s;
    const std::uint64_t offset = (p - range.first) * plan.runs;
    opt.on_progress = [&bar, offset, total](std::uint64_t d, std::uint64_t) { bar.update(offset + d, total); };
    const CampaignResult r = run_campaign(cases[static_cast<std::size_t>(p - range.first)], opt);
    if (r.engine_refused > 0) {
      bar.finish();
      std::fprintf(stderr, "qfusion-sim sweep: point %s: the engine refused its configuration\n",
                   cases[static_cast<std::size_t>(p - range.first)].label.c_str());
      return 2;
    }
    results.push_back(point_result(plan, p, r));
  }
  bar.finish();
  if (sharded) {
    if (!write_text(a.shard_file, sweep_shard_text(plan, k, n, results))) {
      std::fprintf(stderr, "qfusion-sim sweep: cannot write %s\n", a.shard_file.c_str());
      return 1;
    }
  } else {
    if (!a.json.empty() && !write_text(a.json, sweep_json(plan, results))) {
      std::fprintf(stderr, "qfusion-sim sweep: cannot write %s\n", a.json.c_str());
      return 1;
    }
    if (!a.csv.empty() && !write_text(a.csv, sweep_csv(plan, results))) {
      std::fprintf(stderr, "qfusion-sim sweep: cannot write %s\n", a.csv.c_str());
      return 1;
    }
  }
  if (!a.quiet) {
    std::printf("sweep %s: %zu points x %llu runs x %g s; shard %llu/%llu ran points [%llu, %llu)\n",
                plan.fingerprint().c_str(), points, static_cast<unsigned long long>(plan.runs), plan.duration_s,
                static_cast<unsigned long long>(k), static_cast<unsigned long long>(n),
                static_cast<unsigned long long>(range.first), static_cast<unsigned long long>(range.last));
  }
  return 0;
}

}  // namespace

Subcommand add_sweep_command(CLI::App& app) {
  auto a = std::make_shared<SweepArgs>();
  CLI::App* c = app.add_subcommand("sweep", "Parameter sweep: a Monte Carlo per grid point of a scenario file");
  c->add_option("--config", a->config, "Scenario file (TOML: [engine] and [sim], qfusiond's names)")
      ->required()
      ->check(CLI::ExistingFile);
  c->add_option("--vary", a->vary, "KEY=v1,v2,...: a dotted TOML key and its values (repeat for more keys)")
      ->required();
  c->add_option("--runs", a->runs, "Runs per point")->check(CLI::Range(std::uint64_t{1}, std::uint64_t{100000000}))
      ->capture_default_str();
  c->add_option("--duration", a->duration, "Duration of each run [s] (sets sim.duration_s) [default: the file's]")
      ->check(CLI::Range(1.0, 1e7));
  c->add_option("--seed", a->seed, "Campaign seed (sets sim.seed) [default: the file's]")
      ->check(CLI::Range(std::uint64_t{1}, ~std::uint64_t{0}));
  c->add_option("--threads", a->threads, "Worker threads [default: hardware concurrency]")->check(CLI::Range(1u, 1024u));
  c->add_option("--bin", a->bin, "Width of the time bins [s]")->capture_default_str();
  c->add_option("--at", a->at, "Report times [s], comma-separated [default: duration/4, /2, duration]")
      ->delimiter(',');
  c->add_option("--json", a->json, "Write the sweep's JSON (schema qfusion.sweep)");
  c->add_option("--csv", a->csv, "Write one CSV row per grid point");
  c->add_option("--shard", a->shard, "Run only shard K of N (0 <= K < N) of the grid points");
  c->add_option("--shard-file", a->shard_file, "With --shard: write the shard to this file (qfusion-sim merge)");
  c->add_flag("--progress", a->progress, "Show progress on stderr even when it is not a terminal");
  c->add_flag("--quiet", a->quiet, "Print nothing on success");
  return Subcommand{c, [a] { return run_sweep(*a); }};
}

}  // namespace qfusion::sim::app
