#include "qfusion/sim/run.hpp"

#include <algorithm>
#include <array>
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

namespace {

class Runner final : public hal::OutputSink {
 public:
  Runner(Scenario& sc, const core::EngineConfig& cfg, const RunOptions& opt)
      : sc_(sc), engine_(cfg, *this), observer_(opt.observer) {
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
  }

  RunResult run() {
    hal::InputEvent ev{};
    std::uint64_t events = 0;
    while (sc_.next(ev)) {
      if (ev.kind == hal::InputEvent::Kind::Classical) {
        const ClassicalTruth& ct = sc_.last_classical();
        nav_c_.step(ct.t, ct.accel);
        Slot& s = ring_[ct.seq % kRing];
        s.truth = ct;
        s.v_c = nav_c_.velocity();
        s.p_c = nav_c_.position();
        s.valid = true;
        ++res_.classical_samples;
      }
      engine_.on_event(ev);
      if (observer_ != nullptr && (++events & 0x3FFFu) == 0) observer_->on_progress(sc_.progress());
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

  void on_fused(const hal::FusedOutput& out) override {
    ++res_.fused_outputs;
    const Slot& s = ring_[out.seq % kRing];
    if (!s.valid || s.truth.t != out.t || s.truth.seq != out.seq) {
      ++res_.fused_unmatched;
      return;
    }
    const ClassicalTruth& tr = s.truth;
    last_c_[kAccel] = tr.accel - tr.a;
    last_c_[kVelocity] = s.v_c - tr.v;
    last_c_[kPosition] = s.p_c - tr.p;
    last_f_[kAccel] = out.accel - tr.a;
    last_f_[kVelocity] = out.velocity - tr.v;
    last_f_[kPosition] = out.position - tr.p;
    const hal::TimeNs r = out.t - sc_.t_start();
    if (r > 0) {
      for (int q = 0; q < kQuantities; ++q) {
        sum_c_[q] += last_c_[q] * last_c_[q];
        sum_f_[q] += last_f_[q] * last_f_[q];
      }
      ++count_;
    }
    while (next_cp_ < cp_ns_.size() && r >= cp_ns_[next_cp_]) record_checkpoint();
    if (observer_ != nullptr) {
      SampleRecord rec{};
      rec.truth = &tr;
      rec.classical_v = s.v_c;
      rec.classical_p = s.p_c;
      rec.fused = &out;
      observer_->on_sample(rec);
    }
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
  struct Slot {
    ClassicalTruth truth{};
    double v_c = 0.0;
    double p_c = 0.0;
    bool valid = false;
  };
  static constexpr std::size_t kRing = 512;  // power of two: seq % kRing survives seq wrap-around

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
    const double n = count_ > 0 ? static_cast<double>(count_) : 1.0;
    for (int q = 0; q < kQuantities; ++q) {
      ce.classical[q] = ErrorAtTime{dm::sqrt(sum_c_[q] / n), last_c_[q], count_};
      ce.fused[q] = ErrorAtTime{dm::sqrt(sum_f_[q] / n), last_f_[q], count_};
    }
  }

  Scenario& sc_;
  core::Engine engine_;
  core::Nav1D nav_c_{};
  RunObserver* observer_ = nullptr;
  std::array<Slot, kRing> ring_{};
  RunResult res_{};
  std::vector<hal::TimeNs> cp_ns_;
  std::size_t next_cp_ = 0;
  double sum_c_[kQuantities] = {};
  double sum_f_[kQuantities] = {};
  double last_c_[kQuantities] = {};
  double last_f_[kQuantities] = {};
  std::uint64_t count_ = 0;
  double sum_sq_right_ = 0.0;
  std::uint64_t n_right_ = 0;
};

}  // namespace

RunResult run_scenario(const ScenarioConfig& scenario, const core::EngineConfig& engine_cfg, const RunOptions& options) {
  auto sc = std::make_unique<Scenario>(scenario);
  auto runner = std::make_unique<Runner>(*sc, engine_cfg, options);
  return runner->run();
}

}  // namespace qfusion::sim
