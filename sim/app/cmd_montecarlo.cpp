// qfusion-sim montecarlo --study NAME [--runs N] [--duration S] [--seed N]
//   [--threads N] [--bin S] [--cases a,b] [--out PREFIX] [--keep-runs]
//   [--classical-rate HZ] [--no-predict] [--smooth] [--progress] [--quiet]
// qfusion-sim montecarlo --config FILE [...]: one case, the scenario file's
//   (scenario_file.hpp); --seed, --duration, --classical-rate given win over it.
//
// Runs a named study (docs/montecarlo-schema.md) on a thread pool, writes
// PREFIX.json and PREFIX.csv (and PREFIX.runs.csv with --keep-runs), and
// prints the checkpoint table.
#include "cmd_montecarlo.hpp"

#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "csv_writer.hpp"
#include "scenario_file.hpp"
#include "qfusion/sim/montecarlo.hpp"

namespace qfusion::sim::app {

namespace {

struct McArgs {
  std::string study = "figs6-8";
  std::uint64_t runs = 0;
  double duration = 0.0;
  std::uint64_t seed = 1;
  unsigned threads = 0;
  double bin = 1.0;
  double classical_rate = 0.0;  // 0: each case's own
  double output_bias_tau_s = -1.0;  // < 0: each case's own
  std::vector<std::string> cases;
  std::string out;
  bool keep_runs = false;
  bool no_predict = false;
  bool smooth = false;
  bool no_window_smoother = false;
  bool progress = false;
  bool quiet = false;
  std::string config;              // a scenario file: the study is its one case
  ScenarioOverrides given;         // --seed, --duration given (with --config)
};

long peak_rss_kb() {
  rusage ru{};
  if (getrusage(RUSAGE_SELF, &ru) != 0) return -1;
  return ru.ru_maxrss;  // kB on Linux
}

// A progress bar with ETA on stderr.
class ProgressBar {
 public:
  explicit ProgressBar(bool on) : on_(on), start_(std::chrono::steady_clock::now()) {}
  void update(std::uint64_t done, std::uint64_t total) {
    if (!on_ || total == 0) return;
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const double f = static_cast<double>(done) / static_cast<double>(total);
    const int width = 30;
    const int fill = static_cast<int>(f * width);
    char bar[width + 1];
    for (int i = 0; i < width; ++i) bar[i] = i < fill ? '#' : '.';
    bar[width] = '\0';
    const double eta = done > 0 ? el * (1.0 - f) / f : 0.0;
    std::fprintf(stderr, "\rmontecarlo [%s] %llu/%llu runs  %.1f s  ETA %.1f s   ", bar,
                 static_cast<unsigned long long>(done), static_cast<unsigned long long>(total), el, eta);
    std::fflush(stderr);
    shown_ = true;
  }
  void finish() {
    if (shown_) {
      std::fprintf(stderr, "\n");
      std::fflush(stderr);
    }
  }

 private:
  bool on_;
  bool shown_ = false;
  std::chrono::steady_clock::time_point start_;
};

void write_file(const std::string& path, const std::string& text) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) throw std::runtime_error("cannot open " + path);
  const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  if (std::fclose(f) != 0 || !ok) throw std::runtime_error("write error on " + path);
}

void print_table(std::FILE* out, const StudyResult& r) {
  const StudyConfig& st = r.config;
  std::fprintf(out, "%s\n%llu runs x %g s per case, seed %llu\n\n", st.title.c_str(),
               static_cast<unsigned long long>(st.runs), st.duration_s, static_cast<unsigned long long>(st.seed));
  std::fprintf(out, "%-24s %7s %11s %11s %11s %11s %11s %11s %11s\n", "case", "t [s]", "v cl", "v fused",
               "v pred", "p cl", "p fused", "p pred", "a fused");
  for (std::size_t i = 0; i < r.cases.size(); ++i) {
    const CampaignResult& c = r.cases[i];
    for (double t : st.checkpoints_s) {
      const std::size_t b = c.bin_at(t);
      if (b >= c.bins) continue;
      std::fprintf(out, "%-24s %7g %11.4e %11.4e %11.4e %11.4e %11.4e %11.4e %11.4e\n", st.cases[i].name.c_str(),
                   c.t_s[b], c.rms_at(b, RunBins::kClassicalV), c.rms_at(b, RunBins::kFusedV),
                   c.rms_pred(b, kPredVelocity), c.rms_at(b, RunBins::kClassicalP), c.rms_at(b, RunBins::kFusedP),
                   c.rms_pred(b, kPredPosition), c.rms_bin(b, 3));
    }
  }
  for (std::size_t i = 0; i < r.cases.size(); ++i) {
    const CampaignResult& c = r.cases[i];
    if (!c.smoothed) continue;
    if (i == 0 || !r.cases[i - 1].smoothed) {
      std::fprintf(out, "\n%-24s %7s %11s %11s %11s %11s %11s %11s\n", "smoothed", "t [s]", "v fused", "v smooth",
                   "v sm sigma", "p fused", "p smooth", "p sm sigma");
    }
    for (double t : st.checkpoints_s) {
      const std::size_t b = c.bin_at(t);
      if (b >= c.bins) continue;
      std::fprintf(out, "%-24s %7g %11.4e %11.4e %11.4e %11.4e %11.4e %11.4e\n", st.cases[i].name.c_str(), c.t_s[b],
                   c.rms_at(b, RunBins::kFusedV), c.rms_smooth(b, kSmoothVelocityError),
                   c.rms_smooth(b, kSmoothVelocitySigma), c.rms_at(b, RunBins::kFusedP),
                   c.rms_smooth(b, kSmoothPositionError), c.rms_smooth(b, kSmoothPositionSigma));
    }
    if (c.smooth_failed > 0) {
      std::fprintf(out, "%-24s %llu runs not smoothed (no accepted shot)\n", st.cases[i].name.c_str(),
                   static_cast<unsigned long long>(c.smooth_failed));
    }
  }
  std::fprintf(out, "\n%-24s %10s %10s %10s %11s %11s %10s\n", "fringes", "shots", "accepted", "rejected",
               "undetected", "(slips)", "detected");
  for (std::size_t i = 0; i < r.cases.size(); ++i) {
    const FringeTotals& f = r.cases[i].fringes;
    std::fprintf(out, "%-24s %10llu %10llu %10llu %11llu %11llu %10llu\n", st.cases[i].name.c_str(),
                 static_cast<unsigned long long>(f.shots), static_cast<unsigned long long>(f.accepted),
                 static_cast<unsigned long long>(f.rejected), static_cast<unsigned long long>(f.undetected_wrong),
                 static_cast<unsigned long long>(f.undetected_slips),
                 static_cast<unsigned long long>(f.detected_wrong));
  }
  std::uint64_t runs = 0, steps = 0;
  for (const CampaignResult& c : r.cases) {
    runs += c.runs;
    steps += c.classical_samples;
  }
  std::fprintf(out, "\nwall %.3f s, %u threads, %.1f runs/s, %.4g classical steps/s, peak RSS %ld kB\n", r.wall_s,
               r.threads, r.wall_s > 0 ? static_cast<double>(runs) / r.wall_s : 0.0,
               r.wall_s > 0 ? static_cast<double>(steps) / r.wall_s : 0.0, peak_rss_kb());
}

int run_montecarlo(const McArgs& a) {
  StudyConfig st;
  std::string err;
  if (!a.config.empty()) {
    ScenarioOverrides o = a.given;
    if (a.classical_rate > 0.0) o.classical_rate_hz = a.classical_rate;  // both sensors, same density
    if (!scenario_study(a.config, o, a.runs, st, err)) {
      std::fprintf(stderr, "qfusion-sim montecarlo: %s:\n%s\n", a.config.c_str(), err.c_str());
      return 2;
    }
  } else {
    try {
      st = make_study(a.study, a.seed, a.runs, a.duration);
    } catch (const std::invalid_argument& e) {
      std::fprintf(stderr, "qfusion-sim montecarlo: %s\n", e.what());
      return 2;
    }
  }
  st.bin_s = a.bin;
  if (!a.cases.empty()) {
    std::vector<CaseConfig> keep;
    for (const std::string& n : a.cases) {
      bool found = false;
      for (const CaseConfig& c : st.cases) {
        if (c.name == n) {
          keep.push_back(c);
          found = true;
        }
      }
      if (!found) {
        std::string names;
        for (const CaseConfig& c : st.cases) names += " " + c.name;
        std::fprintf(stderr, "qfusion-sim montecarlo: --cases: no case '%s' in study %s (cases:%s)\n", n.c_str(),
                     a.study.c_str(), names.c_str());
        return 2;
      }
    }
    st.cases = keep;
  }
  if (a.classical_rate > 0.0 && a.config.empty()) {
    try {
      set_classical_rate(st, a.classical_rate);
    } catch (const std::invalid_argument& e) {
      std::fprintf(stderr, "qfusion-sim montecarlo: --classical-rate: %s\n", e.what());
      return 2;
    }
  }
  if (a.output_bias_tau_s >= 0.0) {
    for (CaseConfig& c : st.cases) {
      if (c.engine.mode == core::Mode::QFusion) c.engine.filter.output_bias_tau_s = a.output_bias_tau_s;
    }
  }
  if (a.no_window_smoother) {
    for (CaseConfig& c : st.cases) c.engine.classical.window_smoother = false;
  }
  if (!(a.bin >= 1e-3 && a.bin <= st.duration_s)) {
    std::fprintf(stderr, "qfusion-sim montecarlo: --bin must be in [0.001, duration] s (got %g)\n", a.bin);
    return 2;
  }

  std::unique_ptr<BufferedWriter> runs_csv;
  if (a.keep_runs) {
    if (a.out.empty()) {
      std::fprintf(stderr, "qfusion-sim montecarlo: --keep-runs needs --out\n");
      return 2;
    }
    runs_csv = std::make_unique<BufferedWriter>(a.out + ".runs.csv");
    runs_csv->put(std::string_view(
        "case,run,t_s,classical_accel,classical_velocity,classical_position,fused_accel,fused_velocity,"
        "fused_position,bias_error,fused_velocity_sigma\n"));
  }

  ProgressBar bar(a.progress || (!a.quiet && isatty(STDERR_FILENO) != 0));
  CampaignOptions opt;
  opt.threads = a.threads;
  opt.predict = !a.no_predict;
  opt.smooth = a.smooth;
  opt.on_progress = [&bar](std::uint64_t d, std::uint64_t t) { bar.update(d, t); };
  if (runs_csv) {
    BufferedWriter* w = runs_csv.get();
    opt.on_run = [w, &st](std::uint64_t idx, const RunBins& b, std::span<const double> pred) {
      const std::string& name = st.cases[static_cast<std::size_t>(idx / st.runs)].name;
      const std::uint64_t run = idx % st.runs;
      for (std::size_t k = 0; k < b.bins; ++k) {
        if (!b.reached[k]) continue;
        w->put(std::string_view(name));
        w->put(',');
        w->put(run);
        w->put(',');
        w->put(static_cast<double>(static_cast<hal::TimeNs>(k + 1) * b.bin_ns) / 1e9);
        const int fields[] = {RunBins::kClassicalA, RunBins::kClassicalV, RunBins::kClassicalP, RunBins::kFusedA,
                              RunBins::kFusedV,     RunBins::kFusedP,     RunBins::kBiasError};
        for (int f : fields) {
          w->put(',');
          w->put(b.at[k * RunBins::kAtFields + static_cast<std::size_t>(f)]);
        }
        // The filter's own velocity sigma for this run (0 with --no-predict).
        w->put(',');
        w->put(run_velocity_sigma(pred, k));
        w->put('\n');
      }
    };
  }
  const StudyResult r = run_study(st, opt);
  bar.finish();
  if (runs_csv) runs_csv->flush();
  for (const CampaignResult& c : r.cases) {
    if (c.engine_refused > 0) {
      std::fprintf(stderr, "qfusion-sim montecarlo: the engine refused its configuration\n");
      return 2;
    }
  }
  if (!a.out.empty()) {
    write_file(a.out + ".json", study_json(r, true, peak_rss_kb()));
    write_file(a.out + ".csv", study_csv(r));
  }
  if (!a.quiet) print_table(stdout, r);
  return 0;
}

}  // namespace

MontecarloCommand add_montecarlo_command(CLI::App& app) {
  auto a = std::make_shared<McArgs>();
  std::string studies;
  for (const std::string& n : study_names()) studies += (studies.empty() ? "" : ", ") + n;
  CLI::App* c = app.add_subcommand("montecarlo", "Monte Carlo studies: N runs per case on a thread pool, RMS against time");
  c->add_option("--study", a->study, "Study preset: " + studies)
      ->check(CLI::IsMember(study_names()))
      ->capture_default_str();
  c->add_option("--runs", a->runs, "Runs per case [default: the study's, 1000 for figs6-8, else 200]")
      ->check(CLI::Range(std::uint64_t{1}, std::uint64_t{100000000}));
  c->add_option("--duration", a->duration, "Simulated duration of each run [s] [default: 1000]")
      ->check(CLI::Range(1.0, 1e7));
  c->add_option("--seed", a->seed, "Campaign seed")->capture_default_str();
  c->add_option("--threads", a->threads, "Worker threads [default: hardware concurrency]")
      ->check(CLI::Range(1u, 1024u));
  c->add_option("--bin", a->bin, "Width of the time bins of the RMS curves [s]")->capture_default_str();
  c->add_option("--classical-rate", a->classical_rate,
                "Classical sample rate of every case [Hz]: the same sensor (white noise at constant density) "
                "[default: each case's own, 200 Hz unless the case says otherwise]")
      ->check(CLI::Range(kMinClassicalRateHz, kMaxClassicalRateHz));
  c->add_option("--cases", a->cases, "Run only these cases of the study (comma-separated names)")->delimiter(',');
  c->add_option("--output-bias-tau", a->output_bias_tau_s,
                 "qfusion cases: filter.output_bias_tau_s [s], 0 = off [default: each case's]")
      ->check(CLI::Range(0.0, 1e6));
  c->add_option("--out", a->out, "Write PREFIX.json and PREFIX.csv");
  c->add_flag("--keep-runs", a->keep_runs, "Also write every run's errors at the bin ends to PREFIX.runs.csv");
  c->add_flag("--no-predict", a->no_predict, "Skip the consistency propagator (velocity/position sigma)");
  c->add_flag("--no-window-smoother", a->no_window_smoother,
              "qfusion cases: classical.window_smoother = false (the interpolating window prediction alone)");
  c->add_flag("--smooth", a->smooth,
              "Also smooth every run afterwards (fixed-interval RTS) and report the smoothed errors and sigmas");
  c->add_flag("--progress", a->progress, "Show the progress bar even when stderr is not a terminal");
  c->add_flag("--quiet", a->quiet, "Print nothing on success");
  c->add_option("--config", a->config,
                "Scenario file (docs/scenarios.md): the study is its one case \"scenario\" [default runs: 200]; "
                "--seed, --duration, --classical-rate given explicitly win over the file")
      ->excludes(c->get_option("--study"));
  return MontecarloCommand{c, [a, c] {
    if (c->get_option("--seed")->count() > 0) a->given.seed = a->seed;
    if (c->get_option("--duration")->count() > 0) a->given.duration_s = a->duration;
    return run_montecarlo(*a);
  }};
}

}  // namespace qfusion::sim::app
