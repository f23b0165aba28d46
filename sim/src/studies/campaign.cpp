// The Monte Carlo campaign runner (montecarlo.hpp): R runs of a case on a
// pool of threads, each run into its own buffer, the buffers reduced into
// the totals strictly in run-index order (bit-identical for any thread
// count), and a study as its cases one after the other.
#include "qfusion/sim/montecarlo.hpp"

#include "campaign_smooth.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <utility>

#include "qfusion/core/channel_combiner.hpp"
#include "qfusion/core/dmath.hpp"
#include "qfusion/sim/covariance_propagator.hpp"
#include "qfusion/sim/rng.hpp"

namespace qfusion::sim {

namespace dm = core::dm;

namespace {

hal::TimeNs to_ns(double s) { return static_cast<hal::TimeNs>(dm::round_half_away(s * 1e9)); }

using Propagator = CovariancePropagator;

// --- One run -------------------------------------------------------------------

struct RunRecord {
  RunBins bins;
  std::vector<double> pred;  // bins * kPredFields
  std::vector<double> smooth;  // bins * kSmoothFields (CampaignOptions::smooth)
  bool smooth_ok = false;
  FringeTotals fringes;
  std::uint64_t classical = 0;
  std::uint64_t unmatched = 0;
  bool refused = false;
  bool ready = false;
};

struct Snapshot {
  hal::TimeNs t_rx = 0;   // from the run start
  hal::TimeNs t_mid = 0;
  Propagator::Mat P{};
  double lag_var = 0.0;   // the output blend's (covariance_propagator.hpp)
};

// The channel whose (s, n) a rejected shot's status carries (see run.hpp
// judge_shot for accepted shots): the engine's pick rule, the channel nearest
// the linear part of its fringe. For the switch combination that is the
// channel the engine used; for the weighted one it is the sharper of the two
// (projection and detection noise are smallest there).
int rejected_ref_channel(const Scenario& sc, const ShotTruth& t) {
  if (t.channels < 2) return 0;
  const core::AtomModel models[2] = {sc.atom_sensor().model(0), sc.atom_sensor().model(1)};
  const double signals[2] = {t.ch[0].signal, t.ch[1].signal};
  return core::channel_nearest_linear_part(models, signals, 2, 0b11);
}

class ShotObserver final : public RunObserver {
 public:
  ShotObserver(const Scenario& sc, FringeTotals& fr, Propagator* prop, std::vector<Snapshot>* snaps)
      : sc_(sc), fr_(fr), prop_(prop), snaps_(snaps) {}

  void on_shot(const ShotRecord& rec) override {
    const hal::ShotStatus& st = *rec.status;
    const bool accepted = st.decision == hal::ShotDecision::Accepted;
    const bool missing = st.decision == hal::ShotDecision::MissingReadout;
    if (!accepted && !missing) {
      ++fr_.rejected;
      if (rec.truth != nullptr && st.branch != 0) {
        const ChannelTruth& ct = rec.truth->ch[rejected_ref_channel(sc_, *rec.truth)];
        if (st.branch != ct.branch || st.fringe != ct.n) ++fr_.detected_wrong;
      }
    }
    if (accepted && prop_ != nullptr) {
      const hal::TimeNs t_mid = st.t_trigger + sc_.two_T_ns() / 2 - sc_.t_start();
      prop_->update_at(t_mid, st);
      Snapshot s;
      s.t_rx = (rec.truth != nullptr ? rec.truth->t_readout : st.t_trigger) - sc_.t_start();
      s.t_mid = t_mid;
      for (int i = 0; i < 4; ++i) for (int j = 0; j < 4; ++j) s.P[i][j] = prop_->P()[i][j];
      s.lag_var = prop_->lag_var();
      snaps_->push_back(s);
    }
  }

 private:
  const Scenario& sc_;
  FringeTotals& fr_;
  Propagator* prop_;
  std::vector<Snapshot>* snaps_;
};

void simulate_run(const CaseConfig& c, const CampaignOptions& opt, std::uint64_t run, std::size_t nbins,
                  hal::TimeNs bin_ns, Propagator& prop, std::vector<Snapshot>& snaps, RunRecord& rec) {
  std::unique_ptr<Scenario> sc = make_scenario(c, run);
  rec.bins.reset(bin_ns, nbins);
  rec.fringes = FringeTotals{};
  snaps.clear();
  prop.reset();
  ShotObserver obs(*sc, rec.fringes, opt.predict ? &prop : nullptr, &snaps);
  RunOptions ro;
  ro.checkpoints_s = {};
  ro.observer = &obs;
  ro.sample_callbacks = false;
  ro.bins = &rec.bins;
  ro.faults = c.faults;
  SmoothFeed feed(obs);
  if (opt.smooth) {
    if (!feed.open()) throw std::runtime_error("cannot create the smoother's temporary files");
    ro.observer = &feed;
    ro.sample_callbacks = true;
    ro.filter_observer = &feed.recorder();
  }
  const RunResult r = run_scenario(*sc, c.engine, ro);
  if (opt.smooth) rec.smooth_ok = smooth_run_bins(feed, c.engine, sc->t_start(), bin_ns, nbins, rec.smooth);
  rec.refused = !r.engine_configured;
  rec.classical = r.classical_samples;
  rec.unmatched = r.fused_unmatched;
  FringeTotals& f = rec.fringes;
  f.shots = r.fringe.shots;
  for (int d = 0; d < static_cast<int>(hal::ShotDecision::kCount); ++d) f.decisions[d] = r.fringe.decisions[d];
  f.accepted = r.fringe.accepted;
  f.undetected_wrong = r.fringe.wrong;
  f.undetected_slips = r.fringe.slips;
  f.undetected_wrong_branch = r.fringe.wrong_branch;
  f.runs_with_undetected = r.fringe.wrong > 0 ? 1 : 0;
  f.no_truth = r.fringe.no_truth;
  f.max_abs_a_error = r.fringe.max_abs_a_error;
  // rms over right fringes back to a sum (the runner's own count).
  const std::uint64_t n_right = r.fringe.accepted - r.fringe.wrong;
  f.n_right = n_right;
  f.sum_sq_a_error_right = r.fringe.rms_a_error_right * r.fringe.rms_a_error_right * static_cast<double>(n_right);

  rec.pred.assign(nbins * kPredFields, 0.0);
  if (opt.predict) {
    // Bin ends in order, each from the newest snapshot whose readout came
    // before it (a sample at the readout's own time still has the old bias).
    prop.reset();
    std::size_t k = 0;
    for (std::size_t b = 0; b < nbins; ++b) {
      const hal::TimeNs tb = static_cast<hal::TimeNs>(b + 1) * bin_ns;
      bool moved = false;
      while (k < snaps.size() && snaps[k].t_rx < tb) {
        ++k;
        moved = true;
      }
      if (moved) prop.set_state(snaps[k - 1].t_mid, snaps[k - 1].P, snaps[k - 1].lag_var);
      double out[kPredFields];
      prop.sigmas_sq_at(tb, out);
      for (int q = 0; q < kPredFields; ++q) rec.pred[b * kPredFields + q] = out[q];
    }
  }
}

}  // namespace

// --- Runs and their reduction ----------------------------------------------------

std::unique_ptr<Scenario> make_scenario(const CaseConfig& c, std::uint64_t run) {
  ScenarioConfig sc = c.scenario;
  sc.run_index = run;
  const ScenarioError e = validate(sc);
  if (!e.ok) {
    throw std::invalid_argument(std::string("case ") + c.name + ": " + e.field + " must be " + e.rule);
  }
  const hal::TimeNs period = to_ns(1.0 / sc.classical.rate_hz);
  std::unique_ptr<TruthProfile> truth = std::make_unique<GaussMarkovTruth>(
      sc.truth, sc.t_start_ns, derive_seed(sc.seed, run, Stream::Truth), period);
  const std::uint64_t extra = derive_seed(sc.seed, run, Stream::TruthExtra);
  switch (c.profile) {
    case ProfileKind::GaussMarkov: break;
    case ProfileKind::Vibration: truth = std::make_unique<VibrationTruth>(std::move(truth), c.vibration, extra); break;
    case ProfileKind::Sled:
      truth = std::make_unique<SledTruth>(std::move(truth), c.sled, sc.duration_s, extra);
      break;
  }
  return std::make_unique<Scenario>(sc, std::move(truth));
}

double FringeTotals::rms_a_error_right() const {
  return n_right > 0 ? dm::sqrt(sum_sq_a_error_right / static_cast<double>(n_right)) : 0.0;
}

double CampaignResult::rms_at(std::size_t b, int field) const {
  if (b >= bins || reached[b] == 0) return 0.0;
  return dm::sqrt(sum_at_sq[b * kAtFields + static_cast<std::size_t>(field)] / static_cast<double>(reached[b]));
}

double CampaignResult::rms_bin(std::size_t b, int q) const {
  if (b >= bins || bin_count[b] == 0) return 0.0;
  return dm::sqrt(sum_bin_sq[b * RunBins::kSumFields + static_cast<std::size_t>(q)] / static_cast<double>(bin_count[b]));
}

double CampaignResult::rms_smooth(std::size_t b, int k) const {
  if (!smoothed || b >= bins || smooth_reached[b] == 0) return 0.0;
  return dm::sqrt(sum_smooth_sq[b * kSmoothFields + static_cast<std::size_t>(k)] /
                  static_cast<double>(smooth_reached[b]));
}

double CampaignResult::rms_pred(std::size_t b, int k) const {
  if (b >= bins || reached[b] == 0) return 0.0;
  return dm::sqrt(sum_pred_sq[b * kPredFields + static_cast<std::size_t>(k)] / static_cast<double>(reached[b]));
}

std::size_t CampaignResult::bin_at(double t) const {
  if (bins == 0) return 0;
  const double k = dm::round_half_away(t / bin_s);
  if (k < 1.0 || k > static_cast<double>(bins)) return bins;
  return static_cast<std::size_t>(k) - 1;
}

namespace {

void add_fringes(FringeTotals& a, const FringeTotals& b) {
  a.shots += b.shots;
  for (int d = 0; d < static_cast<int>(hal::ShotDecision::kCount); ++d) a.decisions[d] += b.decisions[d];
  a.accepted += b.accepted;
  a.rejected += b.rejected;
  a.undetected_wrong += b.undetected_wrong;
  a.undetected_slips += b.undetected_slips;
  a.undetected_wrong_branch += b.undetected_wrong_branch;
  a.detected_wrong += b.detected_wrong;
  a.runs_with_undetected += b.runs_with_undetected;
  a.no_truth += b.no_truth;
  if (b.max_abs_a_error > a.max_abs_a_error) a.max_abs_a_error = b.max_abs_a_error;
  a.sum_sq_a_error_right += b.sum_sq_a_error_right;
  a.n_right += b.n_right;
}

}  // namespace

CampaignResult run_campaign(const CaseConfig& c, const CampaignOptions& opt) {
  const ScenarioError se = validate(c.scenario);
  if (!se.ok) throw std::invalid_argument("case " + c.name + ": " + se.field + " must be " + se.rule);
  const core::ConfigError ce = core::validate(c.engine);
  if (!ce.ok) throw std::invalid_argument("case " + c.name + ": engine." + ce.field + " must be " + ce.rule);
  if (!(opt.bin_s >= 1e-3 && opt.bin_s <= c.scenario.duration_s)) {
    throw std::invalid_argument("bin_s must be in [0.001 s, duration]");
  }
  const auto started = std::chrono::steady_clock::now();
  CampaignResult res;
  res.runs = opt.runs;
  res.bin_s = opt.bin_s;
  const hal::TimeNs bin_ns = to_ns(opt.bin_s);
  const hal::TimeNs dur_ns = to_ns(c.scenario.duration_s);
  res.bins = static_cast<std::size_t>(dur_ns / bin_ns);
  const std::size_t nb = res.bins;
  res.t_s.resize(nb);
  for (std::size_t b = 0; b < nb; ++b) res.t_s[b] = static_cast<double>(static_cast<hal::TimeNs>(b + 1) * bin_ns) / 1e9;  // the double nearest the decimal time
  res.reached.assign(nb, 0);
  res.sum_at_sq.assign(nb * kAtFields, 0.0);
  res.sum_bin_sq.assign(nb * RunBins::kSumFields, 0.0);
  res.bin_count.assign(nb, 0);
  res.sum_pred_sq.assign(nb * kPredFields, 0.0);
  res.smoothed = opt.smooth;
  if (opt.smooth) {
    res.smooth_reached.assign(nb, 0);
    res.sum_smooth_sq.assign(nb * kSmoothFields, 0.0);
  }

  unsigned threads = opt.threads != 0 ? opt.threads : std::thread::hardware_concurrency();
  if (threads == 0) threads = 1;
  if (opt.runs < threads) threads = static_cast<unsigned>(opt.runs > 0 ? opt.runs : 1);
  // Finished runs waiting for their turn in the reduction: a window of slots.
  const std::size_t window = 2 * static_cast<std::size_t>(threads) + 2;
  std::vector<RunRecord> slots(window);

  std::mutex m;
  std::condition_variable cv;
  std::atomic<std::uint64_t> next_run{0};
  std::atomic<std::uint64_t> done{0};
  std::uint64_t reduced = 0;  // guarded by m
  bool abort = false;         // guarded by m
  std::exception_ptr error;   // guarded by m

  auto reduce = [&](const RunRecord& rec, std::uint64_t run) {
    for (std::size_t b = 0; b < nb; ++b) {
      if (rec.bins.reached[b] == 0) continue;
      ++res.reached[b];
      for (int f = 0; f < kAtFields; ++f) {
        const double x = rec.bins.at[b * kAtFields + static_cast<std::size_t>(f)];
        res.sum_at_sq[b * kAtFields + static_cast<std::size_t>(f)] += x * x;
      }
      for (int q = 0; q < RunBins::kSumFields; ++q) {
        res.sum_bin_sq[b * RunBins::kSumFields + static_cast<std::size_t>(q)] +=
            rec.bins.sum_sq[b * RunBins::kSumFields + static_cast<std::size_t>(q)];
      }
      res.bin_count[b] += rec.bins.count[b];
      for (int k = 0; k < kPredFields; ++k) {
        res.sum_pred_sq[b * kPredFields + static_cast<std::size_t>(k)] += rec.pred[b * kPredFields + static_cast<std::size_t>(k)];
      }
    }
    if (opt.smooth && !rec.smooth_ok) ++res.smooth_failed;
    for (std::size_t b = 0; opt.smooth && rec.smooth_ok && b < nb; ++b) {
      if (rec.bins.reached[b] == 0) continue;
      ++res.smooth_reached[b];
      for (int k = 0; k < kSmoothFields; ++k) {
        const double x = rec.smooth[b * kSmoothFields + static_cast<std::size_t>(k)];
        res.sum_smooth_sq[b * kSmoothFields + static_cast<std::size_t>(k)] += x * x;
      }
    }
    add_fringes(res.fringes, rec.fringes);
    res.classical_samples += rec.classical;
    res.fused_unmatched += rec.unmatched;
    if (rec.refused) ++res.engine_refused;
    if (opt.on_run) opt.on_run(run, rec.bins, rec.pred);
  };

  auto worker = [&]() {
    Propagator prop(c.engine);
    std::vector<Snapshot> snaps;
    snaps.reserve(static_cast<std::size_t>(c.scenario.duration_s / c.scenario.atom.shot_period_s) + 8);
    for (;;) {
      const std::uint64_t r = next_run.fetch_add(1);
      if (r >= opt.runs) break;
      {
        std::unique_lock<std::mutex> lk(m);
        cv.wait(lk, [&] { return abort || r < reduced + window; });
        if (abort) break;
      }
      RunRecord& rec = slots[static_cast<std::size_t>(r % window)];  // ours alone until it is marked ready
      try {
        simulate_run(c, opt, r, nb, bin_ns, prop, snaps, rec);
      } catch (...) {
        std::lock_guard<std::mutex> lk(m);
        if (!error) error = std::current_exception();
        abort = true;
        cv.notify_all();
        break;
      }
      ++done;
      {
        std::lock_guard<std::mutex> lk(m);
        rec.ready = true;
        while (!abort && reduced < opt.runs && slots[static_cast<std::size_t>(reduced % window)].ready) {
          RunRecord& head = slots[static_cast<std::size_t>(reduced % window)];
          reduce(head, reduced);
          head.ready = false;
          ++reduced;
        }
      }
      cv.notify_all();
    }
  };

  std::vector<std::thread> pool;
  pool.reserve(threads);
  for (unsigned i = 0; i < threads; ++i) pool.emplace_back(worker);
  if (opt.on_progress) {
    std::unique_lock<std::mutex> lk(m);
    while (!abort && reduced < opt.runs) {
      cv.wait_for(lk, std::chrono::milliseconds(250));
      const std::uint64_t d = done.load();
      lk.unlock();
      opt.on_progress(d, opt.runs);
      lk.lock();
    }
  }
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
  if (opt.on_progress) opt.on_progress(opt.runs, opt.runs);
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  return res;
}

StudyResult run_study(const StudyConfig& st, const CampaignOptions& opt) {
  StudyResult res;
  res.config = st;
  res.threads = opt.threads != 0 ? opt.threads : std::thread::hardware_concurrency();
  if (res.threads == 0) res.threads = 1;
  const auto started = std::chrono::steady_clock::now();
  const std::uint64_t total = st.runs * st.cases.size();
  for (std::size_t i = 0; i < st.cases.size(); ++i) {
    CampaignOptions o = opt;
    o.runs = st.runs;
    o.bin_s = st.bin_s;
    o.checkpoints_s = st.checkpoints_s;
    const std::uint64_t offset = st.runs * i;
    if (opt.on_progress) {
      o.on_progress = [&opt, offset, total](std::uint64_t done, std::uint64_t) { opt.on_progress(offset + done, total); };
    }
    if (opt.on_run) {
      o.on_run = [&opt, offset](std::uint64_t run, const RunBins& b, std::span<const double> pred) {
        opt.on_run(offset + run, b, pred);
      };
    }
    res.cases.push_back(run_campaign(st.cases[i], o));
  }
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  return res;
}

}  // namespace qfusion::sim
