#include "qfusion/sim/run.hpp"

#include <algorithm>
#include <array>
#include <limits>
#include <memory>

#include "qfusion/core/dmath.hpp"
#include "qfusion/core/engine.hpp"
#include "qfusion/core/nav1d.hpp"

namespace qfusion::sim {

namespace dm = core::dm;

ShotVerdict judge_shot(const hal::ShotStatus& st, const ShotTruth& truth, int ref_channel) {
  ShotVerdict v{};
  v.has_truth = true;
  int ref = ref_channel;
  if (ref < 0) {
    ref = 0;
    for (int c = 0; c < core::kMaxChannels; ++c) {
      if ((st.channel_mask >> c) & 1u) {
        ref = c;
        break;
      }
    }
  }
  if (ref >= truth.channels) ref = 0;
  v.ref_channel = ref;
  if (st.decision != hal::ShotDecision::Accepted) return v;
  const ChannelTruth& ct = truth.ch[ref];
  v.dn = st.fringe - ct.n;
  v.wrong_branch = st.branch != ct.branch;
  v.wrong = v.wrong_branch || v.dn != 0;
  v.slip = !v.wrong_branch && v.dn != 0;
  v.a_error = st.a_quantum - truth.a_eff;
  return v;
}

void RunBins::reset(hal::TimeNs width, std::size_t n) {
  bin_ns = width;
  bins = n;
  at.assign(n * kAtFields, 0.0);
  sum_sq.assign(n * kSumFields, 0.0);
  count.assign(n, 0);
  reached.assign(n, 0);
}

namespace {

constexpr hal::TimeNs kNever = std::numeric_limits<hal::TimeNs>::max();

class Runner final : public hal::OutputSink {
 public:
  Runner(Scenario& sc, const core::EngineConfig& cfg, const RunOptions& opt)
      : sc_(sc),
        engine_(cfg, *this),
        observer_(opt.observer),
        sample_observer_(opt.sample_callbacks ? opt.observer : nullptr),
        bins_(opt.bins) {
    engine_.set_filter_observer(opt.filter_observer);
    const double duration_s = static_cast<double>(sc.t_end() - sc.t_start()) * 1e-9;
    std::vector<double> cps;
    for (double t : opt.checkpoints_s) {
      if (t > 0.0 && t <= duration_s * (1.0 + 1e-12)) cps.push_back(t);
    }
    std::sort(cps.begin(), cps.end());
    cps.erase(std::unique(cps.begin(), cps.end()), cps.end());
    for (double t : cps) {
      CheckpointErrors ce{};
      ce.t_s = t;
      res_.checkpoints.push_back(ce);
      cp_ns_.push_back(static_cast<hal::TimeNs>(dm::round_half_away(t * 1e9)));
    }
    res_.engine_configured = engine_.configured();
    next_cp_ns_ = cp_ns_.empty() ? kNever : cp_ns_[0];
    if (bins_ != nullptr && bins_->bins > 0 && bins_->bin_ns > 0) next_bin_ns_ = bins_->bin_ns;
    next_mark_ns_ = next_cp_ns_ < next_bin_ns_ ? next_cp_ns_ : next_bin_ns_;
    t_start_ = sc.t_start();
    if (!opt.faults.empty()) inj_ = std::make_unique<FaultInjector>(sc, opt.faults);
  }

  RunResult run() {
    if (inj_ != nullptr) {
      feed_through_faults();
    } else {
      feed();
    }
    engine_.flush();
    // Checkpoints the samples did not reach exactly (duration not a multiple
    // of the sample period) take the values at the last sample.
    while (next_cp_ < cp_ns_.size()) record_checkpoint();
    res_.counters = engine_.counters();
    res_.final_bias_estimate = engine_.filter().bias();
    res_.final_bias_truth = sc_.classical_sensor().bias();
    if (n_right_ > 0) res_.fringe.rms_a_error_right = dm::sqrt(sum_sq_right_ / static_cast<double>(n_right_));
    if (observer_ != nullptr) observer_->on_progress(1.0);
    return res_;
  }

  void feed() {
    hal::InputEvent ev{};
    std::uint64_t events = 0;
    // With per-sample callbacks each output is scored inside the engine's
    // call, so the observer sees samples and shots in their time order.
    const bool per_sample = sample_observer_ != nullptr;
    for (;;) {
      // Classical samples go straight to the engine, in runs between the
      // shot events (the same sequence of calls as through next()).
      const std::span<const ClassicalTruth> run = sc_.classical_run();
      if (!run.empty()) {
        if (per_sample) {
          feed_run_per_sample(run);
        } else {
          feed_run(run);
        }
        sc_.consume_classical(run.size());
        res_.classical_samples += run.size();
        if (observer_ != nullptr && (events += run.size()) >= 0x4000u) {
          events = 0;
          observer_->on_progress(sc_.progress());
        }
        continue;
      }
      if (!sc_.next(ev)) break;
      engine_.on_event(ev);
    }
  }

  // One run of samples, scored after the engine has seen all of them: the
  // classical-only navigation first (it depends on the readings alone), the
  // engine's outputs kept as they come, then one scoring loop with its sums
  // in registers (Score::add, as score() for one output).
  void feed_run(std::span<const ClassicalTruth> run) {
    const std::size_t n = run.size();
    // The classical-only navigation integrates on the stamped times, as the
    // engine does.
    core::Nav1D nav = nav_c_;
    for (std::size_t k = 0; k < n; ++k) {
      nav.step(run[k].t_stamp, run[k].accel);
      run_v_c_[k] = nav.velocity();
      run_p_c_[k] = nav.position();
    }
    nav_c_ = nav;
    n_out_ = 0;
    in_run_ = true;
    hal::ClassicalSample cs{};
    cs.time_source = hal::TimeSource::Simulated;
    for (std::size_t k = 0; k < n; ++k) {
      const ClassicalTruth& ct = run[k];
      run_k_ = static_cast<std::uint32_t>(k);
      cs.t = ct.t_stamp;
      cs.accel = ct.accel;
      cs.seq = ct.seq;
      cs.status = ct.status;
      engine_.on_classical(cs);
    }
    in_run_ = false;
    score_outputs(run);
  }

  void score_outputs(std::span<const ClassicalTruth> run) {
    Score s = score_;
    const hal::TimeNs t0 = t_start_;
    for (std::size_t j = 0; j < n_out_; ++j) {
      const hal::FusedOutput& out = outs_[j];
      const std::uint32_t k = out_k_[j];
      const ClassicalTruth& tr = run[k];
      if (tr.t_stamp != out.t || tr.seq != out.seq) {
        ++res_.fused_unmatched;
        continue;
      }
      const hal::TimeNs r = s.add(tr, tr.accel, run_v_c_[k], run_p_c_[k], out, t0);
      if (r >= next_mark_ns_) {
        score_ = s;
        marks(r, out, tr);
      }
    }
    score_ = s;
  }

  // One run of samples scored sample by sample, inside the engine's calls.
  void feed_run_per_sample(std::span<const ClassicalTruth> run) {
    hal::ClassicalSample cs{};
    cs.time_source = hal::TimeSource::Simulated;
    for (const ClassicalTruth& ct : run) {
      nav_c_.step(ct.t_stamp, ct.accel);
      cur_ = &ct;
      cur_accel_ = ct.accel;
      cur_v_c_ = nav_c_.velocity();
      cur_p_c_ = nav_c_.position();
      cs.t = ct.t_stamp;
      cs.accel = ct.accel;
      cs.seq = ct.seq;
      cs.status = ct.status;
      engine_.on_classical(cs);
    }
    cur_ = nullptr;
  }

  // Every event through the injector. A classical sample's truth is found
  // by its seq (the injector may drop, repeat or delay samples); both the
  // engine and the classical-only navigation get the delivered reading.
  void feed_through_faults() {
    hal::InputEvent ev{};
    std::uint64_t events = 0;
    while (inj_->next(ev)) {
      if (ev.kind != hal::InputEvent::Kind::Classical) {
        engine_.on_event(ev);
        continue;
      }
      const hal::ClassicalSample& cs = ev.classical;
      nav_c_.step(cs.t, cs.accel);
      cur_ = inj_->truth_of(cs.seq);
      cur_accel_ = cs.accel;
      cur_v_c_ = nav_c_.velocity();
      cur_p_c_ = nav_c_.position();
      engine_.on_event(ev);
      cur_ = nullptr;
      ++res_.classical_samples;
      if (observer_ != nullptr && ++events >= 0x4000u) {
        events = 0;
        observer_->on_progress(sc_.progress());
      }
    }
  }

  // The engine publishes a sample's output inside on_classical for that
  // sample: in a run it is kept with the sample's index (feed_run), else the
  // truth is the sample being fed (cur_).
  void on_fused(const hal::FusedOutput& out) override {
    ++res_.fused_outputs;
    if (in_run_) {
      // One output per sample: a run holds at most kBlock of them.
      if (n_out_ < Scenario::kBlock) {
        outs_[n_out_] = out;
        out_k_[n_out_] = run_k_;
        ++n_out_;
      } else {
        ++res_.fused_unmatched;
      }
    } else {
      fused_now(out);
    }
  }

  // An output outside a run (faults, per-sample callbacks): scored at once.
  // Out of line, so the common path above saves no registers.
  [[gnu::noinline]] void fused_now(const hal::FusedOutput& out) {
    const ClassicalTruth* tr = cur_;
    // Through the injector a stamp may have been moved: match by seq alone.
    if (tr == nullptr || (inj_ == nullptr && tr->t_stamp != out.t) || tr->seq != out.seq) {
      ++res_.fused_unmatched;
      return;
    }
    score(*tr, out);
    if (sample_observer_ != nullptr) {
      SampleRecord rec{};
      rec.truth = tr;
      rec.classical_v = cur_v_c_;
      rec.classical_p = cur_p_c_;
      rec.fused = &out;
      sample_observer_->on_sample(rec);
    }
  }

  // One output against its truth, with the classical-only solution at that
  // sample in cur_accel_, cur_v_c_, cur_p_c_.
  void score(const ClassicalTruth& tr, const hal::FusedOutput& out) {
    const hal::TimeNs r = score_.add(tr, cur_accel_, cur_v_c_, cur_p_c_, out, t_start_);
    if (r >= next_mark_ns_) marks(r, out, tr);
  }

  // A checkpoint or a bin end reached (rare: once per bin).
  void marks(hal::TimeNs r, const hal::FusedOutput& out, const ClassicalTruth& tr) {
    if (r >= next_cp_ns_) {
      while (next_cp_ < cp_ns_.size() && r >= cp_ns_[next_cp_]) record_checkpoint();
      next_cp_ns_ = next_cp_ < cp_ns_.size() ? cp_ns_[next_cp_] : kNever;
    }
    if (r >= next_bin_ns_) record_bins(r, out, tr);
    next_mark_ns_ = next_cp_ns_ < next_bin_ns_ ? next_cp_ns_ : next_bin_ns_;
  }

  void on_shot(const hal::ShotStatus& st) override {
    FringeSummary& f = res_.fringe;
    ++f.shots;
    const auto d = static_cast<std::size_t>(st.decision);
    if (d < static_cast<std::size_t>(hal::ShotDecision::kCount)) ++f.decisions[d];
    ShotRecord rec{};
    rec.status = &st;
    rec.truth = sc_.shot_truth(st.seq);
    if (st.decision == hal::ShotDecision::Accepted) ++f.accepted;
    if (rec.truth == nullptr) {
      ++f.no_truth;
    } else {
      rec.verdict = judge_shot(st, *rec.truth, reference_channel(st, *rec.truth));
      if (st.decision == hal::ShotDecision::Accepted) {
        const ShotVerdict& v = rec.verdict;
        if (v.wrong) ++f.wrong;
        if (v.wrong_branch) ++f.wrong_branch;
        if (v.slip) ++f.slips;
        const double ae = v.a_error < 0.0 ? -v.a_error : v.a_error;
        if (ae > f.max_abs_a_error) f.max_abs_a_error = ae;
        if (!v.wrong) {
          sum_sq_right_ += v.a_error * v.a_error;
          ++n_right_;
        }
      }
    }
    if (observer_ != nullptr) observer_->on_shot(rec);
  }

 private:
  // Every bin whose end this sample reached gets its values (one sample can
  // close several bins when the bins are shorter than the sample period).
  void record_bins(hal::TimeNs r, const hal::FusedOutput& out, const ClassicalTruth& tr) {
    RunBins& b = *bins_;
    const Score& s = score_;
    const double cum[RunBins::kSumFields] = {s.sum_c[0], s.sum_c[1], s.sum_c[2], s.sum_f[0], s.sum_f[1], s.sum_f[2]};
    while (next_bin_ < b.bins && r >= static_cast<hal::TimeNs>(next_bin_ + 1) * b.bin_ns) {
      double* at = &b.at[next_bin_ * RunBins::kAtFields];
      at[RunBins::kClassicalA] = s.last_c[kAccel];
      at[RunBins::kClassicalV] = s.last_c[kVelocity];
      at[RunBins::kClassicalP] = s.last_c[kPosition];
      at[RunBins::kFusedA] = s.last_f[kAccel];
      at[RunBins::kFusedV] = s.last_f[kVelocity];
      at[RunBins::kFusedP] = s.last_f[kPosition];
      at[RunBins::kAccelSigma] = out.accel_sigma;
      at[RunBins::kBiasError] = out.bias - tr.bias;
      double* sq = &b.sum_sq[next_bin_ * RunBins::kSumFields];
      for (int k = 0; k < RunBins::kSumFields; ++k) {
        sq[k] = cum[k] - bin_cum_[k];
        bin_cum_[k] = cum[k];
      }
      b.count[next_bin_] = static_cast<std::uint32_t>(s.count - bin_count_);
      bin_count_ = s.count;
      b.reached[next_bin_] = 1;
      ++next_bin_;
    }
    next_bin_ns_ = next_bin_ < b.bins ? static_cast<hal::TimeNs>(next_bin_ + 1) * b.bin_ns : kNever;
  }

  // The channel whose (s, n) the engine reports (see judge_shot).
  int reference_channel(const hal::ShotStatus& st, const ShotTruth& truth) const {
    const unsigned both = (1u << core::kMaxChannels) - 1u;
    if (truth.channels < 2 || (st.channel_mask & both) != both) return -1;
    const double atoms = sc_.config().atom.atom.atoms_nominal;
    const double v0 = engine_.resolver(0).measurement_variance(truth.ch[0].signal, atoms);
    const double v1 = engine_.resolver(1).measurement_variance(truth.ch[1].signal, atoms);
    return v0 <= v1 ? 0 : 1;
  }

  void record_checkpoint() {
    CheckpointErrors& ce = res_.checkpoints[next_cp_++];
    ce.reached = true;
    const Score& s = score_;
    const double n = s.count > 0 ? static_cast<double>(s.count) : 1.0;
    for (int q = 0; q < kQuantities; ++q) {
      ce.classical[q] = ErrorAtTime{dm::sqrt(s.sum_c[q] / n), s.last_c[q], s.count};
      ce.fused[q] = ErrorAtTime{dm::sqrt(s.sum_f[q] / n), s.last_f[q], s.count};
    }
  }

  Scenario& sc_;
  core::Engine engine_;
  core::Nav1D nav_c_{};
  RunObserver* observer_ = nullptr;
  RunObserver* sample_observer_ = nullptr;
  RunBins* bins_ = nullptr;
  const ClassicalTruth* cur_ = nullptr;  // the classical sample being fed to the engine
  std::unique_ptr<FaultInjector> inj_;   // when the run has faults
  double cur_accel_ = 0.0;               // its reading (through the injector: the delivered one)
  double cur_v_c_ = 0.0;
  double cur_p_c_ = 0.0;
  RunResult res_{};
  std::vector<hal::TimeNs> cp_ns_;
  std::size_t next_cp_ = 0;
  hal::TimeNs next_cp_ns_ = kNever;
  std::size_t next_bin_ = 0;
  hal::TimeNs next_bin_ns_ = kNever;
  hal::TimeNs next_mark_ns_ = kNever;  // min(next_cp_ns_, next_bin_ns_)
  hal::TimeNs t_start_ = 0;
  double bin_cum_[RunBins::kSumFields] = {};
  std::uint64_t bin_count_ = 0;
  // The running scores: sums of squared errors over the samples after the
  // start, the errors at the last scored sample, how many were summed.
  struct Score {
    double sum_c[kQuantities] = {};
    double sum_f[kQuantities] = {};
    double last_c[kQuantities] = {};
    double last_f[kQuantities] = {};
    std::uint64_t count = 0;

    // One output against its truth, with the classical-only solution
    // (reading, v, p) at that sample; returns the sample's time from the
    // run start.
    hal::TimeNs add(const ClassicalTruth& tr, double accel_c, double v_c, double p_c, const hal::FusedOutput& out,
                    hal::TimeNs t_start) {
      const double ca = accel_c - tr.a, cv = v_c - tr.v, cp = p_c - tr.p;
      const double fa = out.accel - tr.a, fv = out.velocity - tr.v, fp = out.position - tr.p;
      last_c[kAccel] = ca;
      last_c[kVelocity] = cv;
      last_c[kPosition] = cp;
      last_f[kAccel] = fa;
      last_f[kVelocity] = fv;
      last_f[kPosition] = fp;
      const hal::TimeNs r = tr.t - t_start;
      if (r > 0) {
        sum_c[kAccel] += ca * ca;
        sum_c[kVelocity] += cv * cv;
        sum_c[kPosition] += cp * cp;
        sum_f[kAccel] += fa * fa;
        sum_f[kVelocity] += fv * fv;
        sum_f[kPosition] += fp * fp;
        ++count;
      }
      return r;
    }
  };
  Score score_{};
  // The run being fed (feed_run): the classical-only solution at each of its
  // samples, the engine's outputs in order and the sample each came with.
  bool in_run_ = false;
  std::uint32_t run_k_ = 0;
  std::size_t n_out_ = 0;
  std::array<double, Scenario::kBlock> run_v_c_{};
  std::array<double, Scenario::kBlock> run_p_c_{};
  std::array<hal::FusedOutput, Scenario::kBlock> outs_{};
  std::array<std::uint32_t, Scenario::kBlock> out_k_{};
  double sum_sq_right_ = 0.0;
  std::uint64_t n_right_ = 0;
};

}  // namespace

RunResult run_scenario(const ScenarioConfig& scenario, const core::EngineConfig& engine_cfg, const RunOptions& options) {
  auto sc = std::make_unique<Scenario>(scenario);
  return run_scenario(*sc, engine_cfg, options);
}

RunResult run_scenario(Scenario& scenario, const core::EngineConfig& engine_cfg, const RunOptions& options) {
  auto runner = std::make_unique<Runner>(scenario, engine_cfg, options);
  return runner->run();
}

}  // namespace qfusion::sim
