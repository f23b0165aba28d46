// Fault runs scored against the truth, and the campaign over faults x seeds.
#include "qfusion/sim/faults_campaign.hpp"

#include <time.h>

#include <atomic>
#include <memory>
#include <mutex>
#include <thread>

#include "qfusion/core/dmath.hpp"
#include "qfusion/core/engine.hpp"
#include "qfusion/sim/run.hpp"

namespace qfusion::sim {

namespace dm = core::dm;

namespace {

bool finite(double x) { return dm::is_finite(x); }

class FaultScorer final : public hal::OutputSink {
 public:
  FaultScorer(Scenario& sc, FaultInjector& inj, const core::EngineConfig& cfg)
      : sc_(sc), inj_(inj), engine_(cfg, *this) {
    // A fault that changes the fringe itself (its contrast or offset) leaves
    // the true (s, n) of every shot as it was: the engine must find it
    // through the changed fringe. Other readout faults replace the signal,
    // and the truth is the (s, n) that signal implies.
    for (const FaultSpec& f : inj.faults()) {
      if (f.kind == FaultKind::ContrastLoss || f.kind == FaultKind::ContrastDrift ||
          f.kind == FaultKind::OffsetDrift) {
        fringe_fault_ = true;
      }
    }
    const auto secs = static_cast<std::size_t>((sc.t_end() - sc.t_start()) / 1'000'000'000);
    res_.v_error.assign(secs + 1, 0.0);
    res_.configured = engine_.configured();
  }

  FaultRunResult run() {
    hal::InputEvent ev{};
    while (inj_.next(ev)) {
      if (ev.kind == hal::InputEvent::Kind::Readout) {
        Delivered& d = delivered_[ev.readout.seq % kRing];
        if (d.seq != ev.readout.seq) d = Delivered{ev.readout.seq, {}, 0};
        if (ev.readout.channel < core::kMaxChannels) {
          d.signal[ev.readout.channel] = ev.readout.signal;
          d.mask = static_cast<std::uint8_t>(d.mask | (1u << ev.readout.channel));
        }
      }
      engine_.on_event(ev);
    }
    engine_.flush();
    while (next_grid_ < res_.v_error.size()) res_.v_error[next_grid_++] = last_e_;
    res_.counters = engine_.counters();
    for (const auto& a : inj_.activity()) res_.injected += a.touched;
    return res_;
  }

  void on_fused(const hal::FusedOutput& out) override {
    ++res_.fused_outputs;
    if (!finite(out.accel) || !finite(out.accel_sigma) || !finite(out.bias) || !finite(out.scale_factor) ||
        !finite(out.velocity) || !finite(out.position)) {
      ++res_.nonfinite;
    }
    const ClassicalTruth* tr = inj_.truth_of(out.seq);
    if (tr == nullptr) return;
    // e(k s) is the error of the last output at or before k s: grid times
    // in an outage keep the value from before it.
    const hal::TimeNs r = tr->t - sc_.t_start();
    auto grid_ns = [this]() { return static_cast<hal::TimeNs>(next_grid_) * 1'000'000'000; };
    while (next_grid_ < res_.v_error.size() && grid_ns() < r) res_.v_error[next_grid_++] = last_e_;
    last_e_ = out.velocity - tr->v;
    if (next_grid_ < res_.v_error.size() && grid_ns() == r) res_.v_error[next_grid_++] = last_e_;
  }

  void on_shot(const hal::ShotStatus& st) override {
    ++res_.shots;
    if (!finite(st.bias) || !finite(st.bias_sigma) || !finite(st.scale_factor)) ++res_.nonfinite;
    if (st.decision == hal::ShotDecision::Accepted) ++res_.accepted;
    const ShotTruth* truth = sc_.shot_truth(st.seq);
    if (truth == nullptr) {
      ++res_.no_truth;
      return;
    }
    if (st.decision != hal::ShotDecision::Accepted) return;
    // The true (s, n) for the signal as delivered (a fault may have changed it).
    ShotTruth t = *truth;
    const Delivered& d = delivered_[st.seq % kRing];
    if (d.seq == st.seq && !fringe_fault_) {
      for (int c = 0; c < t.channels; ++c) {
        if (!((d.mask >> c) & 1u)) continue;
        const core::FringeCandidate tf = true_fringe(sc_.atom_sensor().model(c), d.signal[c], t.a_eff);
        t.ch[c].branch = tf.branch;
        t.ch[c].n = tf.n;
      }
    }
    const ShotVerdict v = judge_shot(st, t, -1);
    if (v.wrong) ++res_.wrong;
    if (v.slip) ++res_.slips;
  }

 private:
  static constexpr std::size_t kRing = 64;
  bool fringe_fault_ = false;
  struct Delivered {
    std::uint32_t seq = 0xFFFFFFFFu;
    double signal[core::kMaxChannels] = {};
    std::uint8_t mask = 0;
  };

  Scenario& sc_;
  FaultInjector& inj_;
  core::Engine engine_;
  FaultRunResult res_{};
  Delivered delivered_[kRing]{};
  std::size_t next_grid_ = 0;
  double last_e_ = 0.0;
};

double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double abs_d(double x) { return x < 0.0 ? -x : x; }

}  // namespace

FaultRunResult run_faulted(const ScenarioConfig& scenario, const core::EngineConfig& engine,
                           std::span<const FaultSpec> faults) {
  auto sc = std::make_unique<Scenario>(scenario);
  FaultInjector inj(*sc, faults);
  auto scorer = std::make_unique<FaultScorer>(*sc, inj, engine);
  return scorer->run();
}

std::uint64_t anomaly_count(const core::EngineCounters& c) {
  using hal::ShotDecision;
  return c.classical_held_nonfinite + c.classical_held_range + c.classical_dropped_time + c.classical_saturated +
         c.classical_seq_gaps + c.classical_time_gaps + c.classical_held_spike + c.classical_held_stuck +
         c.classical_steps + c.trigger_glitches +
         c.triggers_dropped_time + c.triggers_overflow + c.readouts_no_trigger + c.readouts_duplicate +
         c.readouts_bad_channel + c.readouts_late + c.fringe_reacquisitions +
         c.shot_count(ShotDecision::RejectedBadReadout) + c.shot_count(ShotDecision::RejectedNoClassical) +
         c.shot_count(ShotDecision::MissingReadout) + c.shot_count(ShotDecision::RejectedInconsistent) +
         c.shot_count(ShotDecision::RejectedResidual) + c.shot_count(ShotDecision::RejectedInnovation);
}

std::uint64_t rejected_count(const core::EngineCounters& c) {
  return c.shots_total() - c.shot_count(hal::ShotDecision::Accepted);
}

double growth_envelope(const std::vector<double>& e) {
  const auto w = static_cast<std::size_t>(kRecoveryWindowS);
  double env = 0.0;
  for (std::size_t k = w; k < e.size(); ++k) {
    const double g = abs_d(e[k] - e[k - w]);
    if (g > env) env = g;
  }
  return env;
}

double recovery_time(const std::vector<double>& e, double envelope, double t_end_s) {
  const auto w = static_cast<std::size_t>(kRecoveryWindowS);
  if (e.size() <= w) return kNeverRecovered;
  // The last grid time at or after t_end whose growth exceeds the bound.
  const double bound = 2.0 * envelope;
  double last_bad = -1.0;
  for (std::size_t k = e.size(); k-- > w;) {
    const double t = static_cast<double>(k);
    if (t < t_end_s) break;
    if (abs_d(e[k] - e[k - w]) > bound) {
      last_bad = t;
      break;
    }
  }
  if (last_bad < 0.0) return 0.0;
  if (last_bad >= static_cast<double>(e.size() - 1)) return kNeverRecovered;
  return last_bad + 1.0 - t_end_s;
}

std::vector<std::vector<FaultSpec>> default_campaign_rows(double t0_s) {
  std::vector<std::vector<FaultSpec>> out;
  for (int k = 0; k < static_cast<int>(FaultKind::kCount); ++k) {
    FaultSpec f = default_spec(static_cast<FaultKind>(k));
    f.t_s = t0_s;
    out.push_back({f});
  }
  return out;
}

core::EngineConfig campaign_engine_base() {
  core::EngineConfig c{};
  c.classical.max_jump = 0.15;
  c.classical.stuck_samples = 20;
  return c;
}

CampaignResult run_campaign(const CampaignConfig& cfg, const std::function<void(std::size_t, std::size_t)>& progress) {
  const std::size_t nf = cfg.rows.size(), ns = cfg.seeds.size();
  // Job j < ns: the fault-free run of seed j; then fault (j - ns) / ns, seed (j - ns) % ns.
  const std::size_t jobs = ns + nf * ns;
  std::vector<FaultRunResult> results(jobs);
  std::vector<double> cpu(jobs, 0.0);
  std::atomic<std::size_t> next{0};
  std::atomic<std::size_t> done{0};
  std::mutex progress_mutex;
  auto worker = [&]() {
    for (;;) {
      const std::size_t j = next.fetch_add(1);
      if (j >= jobs) return;
      const double c0 = thread_cpu_s();
      ScenarioConfig sc = cfg.scenario;
      sc.seed = cfg.seeds[j < ns ? j : (j - ns) % ns];
      const core::EngineConfig ec = engine_config(sc, cfg.engine);
      if (j < ns) {
        results[j] = run_faulted(sc, ec, {});
      } else {
        results[j] = run_faulted(sc, ec, cfg.rows[(j - ns) / ns]);
      }
      cpu[j] = thread_cpu_s() - c0;
      const std::size_t d = done.fetch_add(1) + 1;
      if (progress) {
        std::lock_guard<std::mutex> lock(progress_mutex);
        progress(d, jobs);
      }
    }
  };
  unsigned threads = cfg.threads != 0 ? cfg.threads : std::thread::hardware_concurrency();
  if (threads == 0) threads = 1;
  if (threads > jobs) threads = static_cast<unsigned>(jobs > 0 ? jobs : 1);
  std::vector<std::thread> pool;
  for (unsigned i = 1; i < threads; ++i) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();

  // Reduction in job order: the result does not depend on the thread count.
  CampaignResult out;
  for (std::size_t j = 0; j < jobs; ++j) {
    out.shots += results[j].shots;
    out.wrong += results[j].wrong;
    out.nonfinite += results[j].nonfinite;
    out.cpu_s += cpu[j];
    if (j < ns) out.free_wrong += results[j].wrong;
  }
  for (std::size_t f = 0; f < nf; ++f) {
    CampaignRow row;
    row.faults = cfg.rows[f];
    row.t_start_s = row.faults.empty() ? 0.0 : row.faults[0].t_s;
    for (const FaultSpec& fs : row.faults) {
      const FaultKindInfo& info = kind_info(fs.kind);
      if (!row.name.empty()) row.name += "+";
      row.name += info.name;
      const bool ends = info.transient && fs.end_s() < kNeverRecovered;
      if (!ends) row.transient = false;
      if (fs.t_s < row.t_start_s) row.t_start_s = fs.t_s;
      const double end = ends ? fs.end_s() : fs.t_s;
      if (end > row.t_end_s) row.t_end_s = end;
    }
    for (std::size_t s = 0; s < ns; ++s) {
      const FaultRunResult& free = results[s];
      const FaultRunResult& r = results[ns + f * ns + s];
      const std::uint64_t a1 = anomaly_count(r.counters), a0 = anomaly_count(free.counters);
      row.detections += a1 > a0 ? a1 - a0 : 0;
      const std::uint64_t r1 = rejected_count(r.counters), r0 = rejected_count(free.counters);
      row.rejected += r1 > r0 ? r1 - r0 : 0;
      row.wrong += r.wrong;
      row.slips += r.slips;
      row.nonfinite += r.nonfinite;
      row.shots += r.shots;
      row.injected += r.injected;
      double peak = 0.0, peak_free = 0.0;
      const auto k0 = static_cast<std::size_t>(row.t_start_s);
      for (std::size_t k = k0; k < r.v_error.size(); ++k) {
        if (abs_d(r.v_error[k]) > peak) peak = abs_d(r.v_error[k]);
        if (abs_d(free.v_error[k]) > peak_free) peak_free = abs_d(free.v_error[k]);
      }
      if (peak > row.peak_dv) row.peak_dv = peak;
      const double pr = peak_free > 0.0 ? peak / peak_free : 0.0;
      if (pr > row.peak_ratio) row.peak_ratio = pr;
      const double fe = r.v_error.empty() ? 0.0 : abs_d(r.v_error.back());
      const double fe0 = free.v_error.empty() ? 0.0 : abs_d(free.v_error.back());
      const double fr = fe0 > 0.0 ? fe / fe0 : 0.0;
      if (fr > row.final_ratio) row.final_ratio = fr;
      const double rec = recovery_time(r.v_error, growth_envelope(free.v_error), row.t_end_s);
      if (rec > row.recovery_s) row.recovery_s = rec;
    }
    if (row.transient && row.recovery_s > out.worst_recovery_s) out.worst_recovery_s = row.recovery_s;
    out.rows.push_back(row);
  }
  return out;
}

}  // namespace qfusion::sim
