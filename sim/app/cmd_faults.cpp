// qfusion-sim faults [--fault SPEC]... [--combine] [--seeds N] [--seed-base N]
//   [--duration S] [--t0 S] [--threads N] [--csv FILE] [--markdown]
//   [--max-jump A] [--stuck-samples N] [--reacquire-after K] [--progress]
//
// Runs every fault (default: each kind at its defaults, starting at --t0)
// over --seeds seeds against the fault-free run of the same seed and prints
// one row per fault (docs/faults.md defines every column). Exit code 0 when
// the campaign met its goals (no undetected wrong fringe, no NaN/inf, every
// transient fault recovered within 60 s), 3 when not, 2 on bad arguments.
#include "cmd_faults.hpp"

#include <sys/resource.h>

#include <chrono>
#include <memory>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "qfusion/core/config.hpp"
#include "qfusion/sim/faults_campaign.hpp"

namespace qfusion::sim::app {

namespace {

constexpr int kExitGoalsMissed = 3;
constexpr double kRecoveryGoalS = 60.0;

struct FaultArgs {
  std::vector<std::string> faults;
  bool combine = false;
  std::uint64_t seeds = 10;
  std::uint64_t seed_base = 1;
  double duration = 5000.0;
  double t0 = 300.0;
  unsigned threads = 0;
  std::string csv;
  bool markdown = false;
  double max_jump = campaign_engine_base().classical.max_jump;
  // Set only by --estimate-scale-factor / --no-estimate-scale-factor;
  // otherwise the engine's default (qfusion mode: on).
  std::optional<bool> estimate_scale_factor;
  int stuck_samples = 20;
  int reacquire_after = core::ResolverConfig{}.reacquire_after;
  bool progress = false;
};

std::string fmt_rec(double r) {
  if (!(r < kNeverRecovered)) return "never";
  char b[32];
  std::snprintf(b, sizeof b, "%.0f", r);
  return b;
}

double process_cpu_s() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
}

// A row's label: the spec as given on the command line, else the fault names.
std::string label(const CampaignRow& row, const std::vector<std::string>& given, std::size_t i) {
  return i < given.size() && !given[i].empty() ? given[i] : row.name;
}

void print_table(std::FILE* f, const CampaignResult& r, bool md, const std::vector<std::string>& given) {
  const char* hdr[] = {"fault", "detections", "rejected", "wrong", "slips", "nan", "peak dv m/s", "peak ratio",
                       "final ratio", "recovery s"};
  if (md) {
    std::fprintf(f, "|");
    for (const char* h : hdr) std::fprintf(f, " %s |", h);
    std::fprintf(f, "\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  } else {
    std::fprintf(f, "%-24s %10s %9s %6s %6s %4s %13s %10s %11s %10s\n", hdr[0], hdr[1], hdr[2], hdr[3], hdr[4],
                 hdr[5], hdr[6], hdr[7], hdr[8], hdr[9]);
  }
  for (std::size_t i = 0; i < r.rows.size(); ++i) {
    const CampaignRow& row = r.rows[i];
    const std::string name = label(row, given, i);
    const std::string rec = fmt_rec(row.recovery_s) + (row.transient ? "" : " (step)");
    if (md) {
      std::fprintf(f, "| `%s` | %llu | %llu | %llu | %llu | %llu | %.4g | %.3g | %.3g | %s |\n", name.c_str(),
                   static_cast<unsigned long long>(row.detections), static_cast<unsigned long long>(row.rejected),
                   static_cast<unsigned long long>(row.wrong), static_cast<unsigned long long>(row.slips),
                   static_cast<unsigned long long>(row.nonfinite), row.peak_dv, row.peak_ratio, row.final_ratio,
                   rec.c_str());
    } else {
      std::fprintf(f, "%-24s %10llu %9llu %6llu %6llu %4llu %13.4g %10.3g %11.3g %10s\n", name.c_str(),
                   static_cast<unsigned long long>(row.detections), static_cast<unsigned long long>(row.rejected),
                   static_cast<unsigned long long>(row.wrong), static_cast<unsigned long long>(row.slips),
                   static_cast<unsigned long long>(row.nonfinite), row.peak_dv, row.peak_ratio, row.final_ratio,
                   rec.c_str());
    }
  }
}

bool write_csv(const std::string& path, const CampaignResult& r) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return false;
  std::fprintf(f, "fault,spec,detections,rejected,wrong,slips,nonfinite,shots,injected,peak_dv,peak_ratio,"
                  "final_ratio,recovery_s,transient\n");
  for (const CampaignRow& row : r.rows) {
    std::string spec;
    for (const FaultSpec& fs : row.faults) {
      if (!spec.empty()) spec += ';';
      spec += to_spec(fs);
    }
    std::fprintf(f, "%s,\"%s\",%llu,%llu,%llu,%llu,%llu,%llu,%llu,%.6g,%.6g,%.6g,%s,%d\n", row.name.c_str(),
                 spec.c_str(), static_cast<unsigned long long>(row.detections),
                 static_cast<unsigned long long>(row.rejected), static_cast<unsigned long long>(row.wrong),
                 static_cast<unsigned long long>(row.slips), static_cast<unsigned long long>(row.nonfinite),
                 static_cast<unsigned long long>(row.shots), static_cast<unsigned long long>(row.injected),
                 row.peak_dv, row.peak_ratio, row.final_ratio, fmt_rec(row.recovery_s).c_str(),
                 row.transient ? 1 : 0);
  }
  return std::fclose(f) == 0;
}

int run_faults(const FaultArgs& a) {
  CampaignConfig cfg{};
  cfg.scenario.duration_s = a.duration;
  cfg.engine = campaign_engine_base();
  cfg.engine.classical.max_jump = a.max_jump;
  cfg.engine.classical.stuck_samples = a.stuck_samples;
  cfg.engine.resolver.reacquire_after = a.reacquire_after;
  if (a.estimate_scale_factor) cfg.engine.filter.estimate_scale_factor = *a.estimate_scale_factor;
  cfg.threads = a.threads;
  for (std::uint64_t s = 0; s < a.seeds; ++s) cfg.seeds.push_back(a.seed_base + s);
  std::vector<std::string> given;  // row labels for explicit specs
  if (a.faults.empty()) {
    cfg.rows = default_campaign_rows(a.t0);
  } else {
    std::vector<FaultSpec> all;
    for (const std::string& spec : a.faults) {
      const FaultParse p = parse_faults(spec);
      if (!p.ok) {
        std::fprintf(stderr, "qfusion-sim faults: --fault %s\n", p.error.c_str());
        return 2;
      }
      for (const FaultSpec& f : p.faults) {
        if (a.combine) {
          all.push_back(f);
        } else {
          cfg.rows.push_back({f});
          given.push_back(p.faults.size() == 1 ? spec : std::string());
        }
      }
    }
    if (a.combine) cfg.rows.push_back(all);
  }
  for (const auto& row : cfg.rows) {
    for (const FaultSpec& f : row) {
      if (!(f.t_s < a.duration)) {
        std::fprintf(stderr, "qfusion-sim faults: %s starts at %g s, after the run's end (%g s)\n",
                     kind_info(f.kind).name, f.t_s, a.duration);
        return 2;
      }
    }
  }
  {
    ScenarioConfig sc = cfg.scenario;
    const ScenarioError se = validate(sc);
    const core::ConfigError ce = core::validate(engine_config(sc, cfg.engine));
    if (!se.ok || !ce.ok) {
      std::fprintf(stderr, "qfusion-sim faults: invalid configuration: %s\n", se.ok ? ce.field : se.field);
      return 2;
    }
  }
  const auto t0 = std::chrono::steady_clock::now();
  const double cpu0 = process_cpu_s();
  const bool show = a.progress;
  const CampaignResult r = run_campaign(cfg, [show](std::size_t done, std::size_t total) {
    // One line per 5 % (the runs finish out of order; done only grows).
    if (!show || (done * 20 / total == (done - 1) * 20 / total && done != total)) return;
    std::fprintf(stderr, "qfusion-sim faults: %zu / %zu runs\n", done, total);
    std::fflush(stderr);
  });
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double cpu = process_cpu_s() - cpu0;

  print_table(stdout, r, a.markdown, given);
  bool recovered = true;
  for (const CampaignRow& row : r.rows) {
    if (row.transient && !(row.recovery_s <= kRecoveryGoalS)) recovered = false;
  }
  std::printf("\nseeds %llu x %.0f s; faults %zu; shots %llu (fault-free runs included); wall %.1f s, CPU %.1f s\n",
              static_cast<unsigned long long>(a.seeds), a.duration, r.rows.size(),
              static_cast<unsigned long long>(r.shots), wall, cpu);
  std::printf("undetected wrong fringes %llu (fault-free runs: %llu); non-finite outputs %llu; "
              "worst recovery after a transient fault %s s\n",
              static_cast<unsigned long long>(r.wrong), static_cast<unsigned long long>(r.free_wrong),
              static_cast<unsigned long long>(r.nonfinite), fmt_rec(r.worst_recovery_s).c_str());
  if (!a.csv.empty() && !write_csv(a.csv, r)) {
    std::fprintf(stderr, "qfusion-sim faults: cannot write %s\n", a.csv.c_str());
    return 1;
  }
  const bool goals = r.wrong == 0 && r.nonfinite == 0 && recovered;
  std::printf("goals %s\n", goals ? "met" : "MISSED");
  return goals ? 0 : kExitGoalsMissed;
}

}  // namespace

Subcommand add_faults_command(CLI::App& app) {
  auto args = std::make_shared<FaultArgs>();
  CLI::App* c = app.add_subcommand("faults", "Fault campaign: every fault over several seeds against the fault-free run");
  c->add_option("--fault", args->faults,
                "Fault spec NAME@t=S,dur=S,rate=R,size=X (repeatable; ';' separates several); default: every kind")
      ->type_name("SPEC");
  c->add_flag("--combine", args->combine, "Run the given faults together as one row");
  c->add_option("--seeds", args->seeds, "Seeds per fault")->check(CLI::Range(1, 100000))->capture_default_str();
  c->add_option("--seed-base", args->seed_base, "First seed")->capture_default_str();
  c->add_option("--duration", args->duration, "Simulated seconds per run")
      ->check(CLI::Range(20.0, 1e6))
      ->capture_default_str();
  c->add_option("--t0", args->t0, "Start of every default fault [s]")->check(CLI::Range(0.0, 1e6))->capture_default_str();
  c->add_option("--threads", args->threads, "Worker threads (0: one per core)")->capture_default_str();
  c->add_option("--csv", args->csv, "Also write the table as CSV to FILE");
  c->add_flag("--markdown", args->markdown, "Print the table as Markdown");
  c->add_option("--max-jump", args->max_jump, "Engine classical.max_jump [m/s^2] (0: off)")
      ->check(CLI::Range(0.0, 1e6))
      ->capture_default_str();
  c->add_option("--stuck-samples", args->stuck_samples, "Engine classical.stuck_samples (0: off)")
      ->check(CLI::Range(0, 1000000))
      ->capture_default_str();
  c->add_option("--reacquire-after", args->reacquire_after, "Engine resolver.reacquire_after (0: off)")
      ->check(CLI::Range(0, 1000))
      ->capture_default_str();
  auto estimate_sf = std::make_shared<bool>(false);
  CLI::Option* estimate_sf_opt =
      c->add_flag("--estimate-scale-factor,!--no-estimate-scale-factor", *estimate_sf,
                  "The engine's scale-factor state, on or off [default: the engine's, on]");
  c->add_flag("--progress", args->progress, "Show progress on stderr");
  Subcommand s;
  s.cmd = c;
  s.run = [args, estimate_sf, estimate_sf_opt]() {
    if (estimate_sf_opt->count() > 0) args->estimate_scale_factor = *estimate_sf;  // the last one given
    return run_faults(*args);
  };
  return s;
}

}  // namespace qfusion::sim::app
