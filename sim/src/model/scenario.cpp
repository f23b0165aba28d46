#include "qfusion/sim/scenario.hpp"

#include <algorithm>
#include <cstdio>
#include <limits>
#include <string>

#include "qfusion/core/dmath.hpp"
#include "qfusion/sim/contract.hpp"

namespace qfusion::sim {

namespace dm = core::dm;

namespace {

constexpr hal::TimeNs kNever = std::numeric_limits<hal::TimeNs>::max();

hal::TimeNs to_ns(double s) { return static_cast<hal::TimeNs>(dm::round_half_away(s * 1e9)); }

ScenarioError fail(const char* field, const char* rule, double value) { return ScenarioError{false, field, rule, value}; }

bool finite(double x) { return dm::is_finite(x); }
bool in_range(double x, double lo, double hi) { return finite(x) && x >= lo && x <= hi; }

const ScenarioConfig& checked(const ScenarioConfig& cfg) {
  const ScenarioError e = validate(cfg);
  if (!e.ok) {
    // Programs validate() first and report the error themselves.
    char what[256];
    std::snprintf(what, sizeof what, "scenario config: %s must be %s (got %f)", e.field, e.rule, e.value);
    contract_violation(what);
  }
  return cfg;
}

hal::TimeNs period_for(const ScenarioConfig& cfg) { return to_ns(1.0 / cfg.classical.rate_hz); }

std::unique_ptr<TruthProfile> default_truth(const ScenarioConfig& cfg) {
  checked(cfg);
  return std::make_unique<GaussMarkovTruth>(cfg.truth, cfg.t_start_ns,
                                            derive_seed(cfg.seed, cfg.run_index, Stream::Truth), period_for(cfg));
}

}  // namespace

ScenarioError validate(const ScenarioConfig& cfg) {
  if (!in_range(cfg.duration_s, 1e-3, 1e8)) return fail("duration_s", "in [0.001, 1e8] s", cfg.duration_s);
  if (cfg.t_start_ns < 0 || cfg.t_start_ns > (std::int64_t{1} << 62)) {
    return fail("t_start_ns", "in [0, 2^62] ns", static_cast<double>(cfg.t_start_ns));
  }
  const auto& c = cfg.classical;
  if (!in_range(c.rate_hz, 1.0, 1e5)) return fail("classical.rate_hz", "in [1, 1e5] Hz", c.rate_hz);
  if (!in_range(c.white_sigma, 0.0, 1e3)) return fail("classical.white_sigma", "in [0, 1e3] m/s^2", c.white_sigma);
  if (!in_range(c.range, 1e-6, 1e7)) return fail("classical.range", "in [1e-6, 1e7] m/s^2", c.range);
  if (!in_range(c.const_bias, -c.range, c.range)) return fail("classical.const_bias", "within +-classical.range", c.const_bias);
  if (!in_range(c.const_bias_sigma, 0.0, 1e3)) {
    return fail("classical.const_bias_sigma", "in [0, 1e3] m/s^2", c.const_bias_sigma);
  }
  if (!in_range(c.gm_sigma, 0.0, 1e3)) return fail("classical.gm_sigma", "in [0, 1e3] m/s^2", c.gm_sigma);
  if (!in_range(c.gm_tau_s, 1e-3, 1e12)) return fail("classical.gm_tau_s", "in [1e-3, 1e12] s", c.gm_tau_s);
  if (!in_range(c.scale_factor, -0.5, 0.5)) return fail("classical.scale_factor", "in [-0.5, 0.5]", c.scale_factor);
  if (!in_range(c.quantisation, 0.0, c.range)) return fail("classical.quantisation", "in [0, classical.range] m/s^2", c.quantisation);
  if (!in_range(c.timestamp_jitter_s, 0.0, 0.49 / c.rate_hz)) {
    return fail("classical.timestamp_jitter_s", "in [0, 0.49 / classical.rate_hz] s", c.timestamp_jitter_s);
  }
  if (const char* aa = anti_alias_error(c.anti_alias)) {
    return fail("classical.anti_alias", aa, c.anti_alias.kind == AntiAliasKind::Butterworth ? c.anti_alias.order : -1);
  }

  const auto& t = cfg.truth;
  if (!in_range(t.sigma_a, 0.0, 1e4)) return fail("truth.sigma_a", "in [0, 1e4] m/s^2", t.sigma_a);
  if (!(finite(t.corner_hz) && t.corner_hz > 0.0 && t.corner_hz <= 0.05 * c.rate_hz)) {
    return fail("truth.corner_hz", "in (0, classical.rate_hz / 20] Hz", t.corner_hz);
  }

  const auto& a = cfg.atom;
  if (a.atom.channels < 1 || a.atom.channels > core::kMaxChannels) {
    return fail("atom.channels", "1 or 2", a.atom.channels);
  }
  if (!in_range(a.atom.wavelength_m, 1e-8, 1e-4)) return fail("atom.wavelength_m", "in [1e-8, 1e-4] m", a.atom.wavelength_m);
  if (!in_range(a.atom.half_interrogation_s, 1e-6, 1.0)) {
    return fail("atom.half_interrogation_s", "in [1e-6, 1] s", a.atom.half_interrogation_s);
  }
  for (int ch = 0; ch < a.atom.channels; ++ch) {
    if (!finite(a.atom.phi0_rad[ch])) return fail("atom.phi0_rad", "finite", a.atom.phi0_rad[ch]);
  }
  if (!in_range(a.atom.contrast, 1e-3, 1.0)) return fail("atom.contrast", "in [0.001, 1]", a.atom.contrast);
  if (!in_range(a.atom.offset, -1.0, 1.0)) return fail("atom.offset", "in [-1, 1]", a.atom.offset);
  if (!in_range(a.atom.atoms_nominal, 1.0, 1e12)) return fail("atom.atoms_nominal", "in [1, 1e12]", a.atom.atoms_nominal);
  const double two_T = 2.0 * a.atom.half_interrogation_s;
  if (!in_range(a.shot_period_s, 1e-3, 1e6) || a.shot_period_s <= two_T) {
    return fail("atom.shot_period_s", "longer than 2T and in [1e-3, 1e6] s", a.shot_period_s);
  }
  if (!in_range(a.trigger_offset_s, 0.0, a.shot_period_s - two_T)) {
    return fail("atom.trigger_offset_s", "in [0, shot_period_s - 2T] s", a.trigger_offset_s);
  }
  if (!in_range(a.readout_latency_s, 0.0, 10.0)) return fail("atom.readout_latency_s", "in [0, 10] s", a.readout_latency_s);
  if (a.window_substeps < 4 || a.window_substeps > WindowQuadrature::kMaxSubsteps || a.window_substeps % 4 != 0) {
    return fail("atom.window_substeps", "a multiple of 4 in [4, 64]", a.window_substeps);
  }
  if (!in_range(a.noise.detection_sigma, 0.0, 10.0)) {
    return fail("atom.noise.detection_sigma", "in [0, 10]", a.noise.detection_sigma);
  }
  if (a.noise.sigma_choice == core::SigmaChoice::Paper && !in_range(a.noise.paper_sigma, 1e-15, 1e3)) {
    return fail("atom.noise.paper_sigma", "in (0, 1e3] m/s^2", a.noise.paper_sigma);
  }
  if (a.noise.model == core::QuantumNoise::Projection) {
    if (a.atom.atoms_nominal > 1e9) return fail("atom.atoms_nominal", "at most 1e9 with projection noise", a.atom.atoms_nominal);
    const double span = (a.atom.offset < 0.0 ? -a.atom.offset : a.atom.offset) + a.atom.contrast;
    if (span > 1.0) return fail("atom.contrast", "with |offset| at most 1 for projection noise (a probability)", span);
  }
  return ScenarioError{};
}

core::EngineConfig engine_config(const ScenarioConfig& cfg, core::EngineConfig base) {
  base.atom = cfg.atom.atom;
  base.quantum = cfg.atom.noise;
  const auto& c = cfg.classical;
  base.classical.rate_hz = c.rate_hz;
  // Quantisation adds a uniform error of variance LSB^2 / 12.
  base.classical.white_sigma = dm::sqrt(c.white_sigma * c.white_sigma + c.quantisation * c.quantisation / 12.0);
  base.classical.range = c.range;
  base.classical.group_delay_s = AntiAliasFilter(c.anti_alias, c.rate_hz).group_delay_s();
  if (base.classical.max_gap_s * c.rate_hz < 2.0) base.classical.max_gap_s = 2.0 / c.rate_hz;
  base.filter.gm_sigma = c.gm_sigma;
  base.filter.gm_tau_s = c.gm_tau_s;
  // The filter's priors: 3 sigma of the simulated truth. In qfusion mode no
  // wider (floors: 1e-4 m/s^2 and 100 ppm, a navigation-grade sensor's
  // datasheet): a prior far wider than the truth lets weak shots move the
  // estimate further than the error itself (docs/RESULTS.md, vibration). Paper
  // mode keeps the engine's defaults as floors, as before.
  const double b0 = c.draw_const_bias ? c.const_bias_sigma : (c.const_bias < 0.0 ? -c.const_bias : c.const_bias);
  const double s0 = c.scale_factor < 0.0 ? -c.scale_factor : c.scale_factor;
  if (base.mode == core::Mode::QFusion) {
    base.filter.const_bias_sigma0 = 3.0 * b0 > 1e-4 ? 3.0 * b0 : 1e-4;
    base.filter.scale_factor_sigma0 = 3.0 * s0 > 1e-4 ? 3.0 * s0 : 1e-4;
  } else {
    if (3.0 * b0 > base.filter.const_bias_sigma0) base.filter.const_bias_sigma0 = 3.0 * b0;
    if (3.0 * s0 > base.filter.scale_factor_sigma0) base.filter.scale_factor_sigma0 = 3.0 * s0;
  }
  return base;
}

// --- Scenario ------------------------------------------------------------------

Scenario::Scenario(const ScenarioConfig& cfg) : Scenario(cfg, default_truth(cfg)) {}

Scenario::Scenario(const ScenarioConfig& cfg, std::unique_ptr<TruthProfile> truth)
    : cfg_(checked(cfg)),
      truth_(std::move(truth)),
      classical_(cfg.classical, period_for(cfg), derive_seed(cfg.seed, cfg.run_index, Stream::ClassicalNoise),
                 derive_seed(cfg.seed, cfg.run_index, Stream::ClassicalBias)),
      aa_(cfg.classical.anti_alias, cfg.classical.rate_hz),
      atom_(cfg.atom, derive_seed(cfg.seed, cfg.run_index, Stream::AtomNoise)),
      clock_(cfg.t_start_ns) {
  if (!truth_) contract_violation("Scenario: no truth profile");
  if (truth_->state().t != cfg.t_start_ns) contract_violation("Scenario: truth must start at t_start_ns");
  if (aa_.on()) truth_->set_sensor_filter(aa_);
  t_start_ = cfg.t_start_ns;
  const hal::TimeNs duration = to_ns(cfg.duration_s);
  t_end_ = t_start_ + duration;
  period_ns_ = period_for(cfg);
  shot_period_ns_ = to_ns(cfg.atom.shot_period_s);
  trigger_offset_ns_ = to_ns(cfg.atom.trigger_offset_s);
  latency_ns_ = to_ns(cfg.atom.readout_latency_s);
  two_T_ns_ = to_ns(2.0 * cfg.atom.atom.half_interrogation_s);
  channels_ = cfg.atom.atom.channels;
  quad_ = WindowQuadrature(two_T_ns_, cfg.atom.window_substeps);
  n_classical_ = static_cast<std::uint64_t>(duration / period_ns_) + 1;
  const hal::TimeNs last_trigger_room = duration - trigger_offset_ns_ - two_T_ns_ - latency_ns_;
  if (last_trigger_room >= 0) {
    const hal::TimeNs n = last_trigger_room / shot_period_ns_ + 1;
    if (n > static_cast<hal::TimeNs>(std::numeric_limits<std::uint32_t>::max())) {
      contract_violation("Scenario: more than 2^32 shots");
    }
    n_shots_ = static_cast<std::uint32_t>(n);
  }
  // Readouts outstanding at once: those whose window ends within one truth
  // block plus the latency, per channel, with margin.
  const hal::TimeNs horizon = static_cast<hal::TimeNs>(kBlock) * period_ns_ + latency_ns_ + 2 * two_T_ns_;
  const auto cap = static_cast<std::size_t>(horizon / shot_period_ns_ + 4) * static_cast<std::size_t>(channels_);
  ro_.assign(cap, hal::ShotReadout{});
  jitter_rng_.reseed(derive_seed(cfg.seed, cfg.run_index, Stream::ClassicalTiming));
  jitter_ns_ = cfg.classical.timestamp_jitter_s * 1e9;
  next_tc_ = n_classical_ > 0 ? t_start_ : kNever;
  next_trigger_t_ = n_shots_ > 0 ? trigger_time(0) : kNever;
  schedule_node_time();
}

void Scenario::schedule_node_time() {
  next_tn_ = sched_shot_ < n_shots_ ? trigger_time(sched_shot_) + quad_.node_offset(sched_node_) : kNever;
}

const ShotTruth* Scenario::shot_truth(std::uint32_t seq) const {
  if (seq >= proc_shot_ || proc_shot_ - seq > kShotHistory) return nullptr;
  const ShotTruth& st = shots_[seq % kShotHistory];
  return st.seq == seq ? &st : nullptr;
}

double Scenario::progress() const {
  const hal::TimeNs span = t_end_ - t_start_;
  return span > 0 ? static_cast<double>(clock_.now() - t_start_) / static_cast<double>(span) : 1.0;
}

void Scenario::fill_block() {
  // The last emitted sample lives in block_, which is about to be rewritten.
  if (last_classical_ != &last_held_) {
    last_held_ = *last_classical_;
    last_classical_ = &last_held_;
  }
  // The points: runs of classical instants on their grid, with the window
  // nodes between them noted (point index, node, classical samples before).
  std::size_t np = 0;
  std::size_t nc = 0;
  std::size_t nn = 0;
  const int last_node = quad_.nodes();
  while (np < kMaxPoints && nc < kBlock) {
    if (next_tc_ < next_tn_) {
      // Every classical instant before the next node, as room allows.
      std::size_t k = std::min(kBlock - nc, kMaxPoints - np);
      const std::uint64_t left = n_classical_ - sched_classical_;
      if (left < k) k = static_cast<std::size_t>(left);
      if (next_tn_ != kNever) {
        const auto before = static_cast<std::uint64_t>((next_tn_ - next_tc_ + period_ns_ - 1) / period_ns_);
        if (before < k) k = static_cast<std::size_t>(before);
      }
      const hal::TimeNs t0 = next_tc_;
      for (std::size_t i = 0; i < k; ++i) pt_time_[np + i] = t0 + static_cast<hal::TimeNs>(i) * period_ns_;
      np += k;
      nc += k;
      sched_classical_ += k;
      next_tc_ = sched_classical_ < n_classical_ ? t0 + static_cast<hal::TimeNs>(k) * period_ns_ : kNever;
    } else {
      if (next_tn_ == kNever) break;
      node_pt_[nn] = static_cast<std::uint16_t>(np);
      node_ci_[nn] = static_cast<std::uint16_t>(nc);
      node_id_[nn] = static_cast<std::int16_t>(sched_node_);
      ++nn;
      pt_time_[np++] = next_tn_;
      if (++sched_node_ == last_node) {
        sched_node_ = 0;
        ++sched_shot_;
      }
      schedule_node_time();
    }
  }
  truth_->advance(std::span<const hal::TimeNs>(pt_time_.data(), np), std::span<TruthPoint>(pt_truth_.data(), np));

  // The classical samples, numbered from the first unscheduled one: the
  // points between the nodes, each segment with its readings in one loop
  // (the deviates drawn ahead in one batch).
  auto seq = static_cast<std::uint32_t>(sched_classical_ - nc);
  const double bias_before = classical_.bias();  // bias at the last sample of the previous block
  const bool sensed = aa_.on();
  classical_.prepare(nc);
  std::size_t ci = 0;
  std::size_t from = 0;
  for (std::size_t k = 0; k <= nn; ++k) {
    const std::size_t to = k < nn ? node_pt_[k] : np;
    const TruthPoint* tp = pt_truth_.data() + from;
    ClassicalTruth* ct = block_.data() + ci;
    const std::uint32_t seq0 = seq;
    const auto put = [tp, ct, seq0, sensed](std::size_t i, const ClassicalSensor::Reading& r) {
      ClassicalTruth& c = ct[i];
      c.t = tp[i].t;
      c.t_stamp = tp[i].t;
      c.seq = seq0 + static_cast<std::uint32_t>(i);
      c.a = tp[i].a;
      c.a_sensed = sensed ? tp[i].a_sensed : tp[i].a;
      c.jerk = tp[i].jerk;
      c.v = tp[i].v;
      c.p = tp[i].p;
      c.bias = r.bias;
      c.accel = r.accel;
      c.status = r.status;
    };
    const std::size_t len = to - from;
    if (sensed) {
      classical_.take_block(len, [tp](std::size_t i) { return tp[i].a_sensed; }, put);
    } else {
      classical_.take_block(len, [tp](std::size_t i) { return tp[i].a; }, put);
    }
    ci += len;
    seq += static_cast<std::uint32_t>(len);
    from = to + 1;
  }
  if (jitter_ns_ > 0.0) {
    for (std::size_t k = 0; k < ci; ++k) {
      const double u = 2.0 * jitter_rng_.uniform() - 1.0;
      block_[k].t_stamp += static_cast<hal::TimeNs>(dm::round_half_away(jitter_ns_ * u));
    }
  }
  // The atom-window nodes; a window's "bias at the trigger" is the bias at the
  // last classical sample before its first node.
  for (std::size_t k = 0; k < nn; ++k) {
    const int node = node_id_[k];
    if (node == 0) {
      window_acc_ = 0.0;
      bias_at_trigger_ = node_ci_[k] > 0 ? block_[node_ci_[k] - 1u].bias : bias_before;
    }
    window_acc_ += quad_.weight(node) * pt_truth_[node_pt_[k]].a;
    if (node == last_node - 1) finish_window();
  }
  block_size_ = ci;
  block_pos_ = 0;
}

void Scenario::finish_window() {
  ShotTruth& st = shots_[proc_shot_ % kShotHistory];
  st = ShotTruth{};
  st.seq = proc_shot_;
  st.t_trigger = trigger_time(proc_shot_);
  st.t_readout = st.t_trigger + two_T_ns_ + latency_ns_;
  st.bias = bias_at_trigger_;
  hal::ShotReadout r[core::kMaxChannels]{};
  atom_.measure(window_acc_, st, r);
  for (int c = 0; c < channels_; ++c) {
    if (ro_count_ == ro_.size()) contract_violation("Scenario: readout queue overflow");
    r[c].seq = proc_shot_;
    r[c].t_rx = st.t_readout;
    ro_[(ro_head_ + ro_count_) % ro_.size()] = r[c];
    ++ro_count_;
  }
  ++proc_shot_;
}

std::span<const ClassicalTruth> Scenario::classical_run() {
  while (block_pos_ == block_size_ && more_to_schedule()) fill_block();
  const hal::TimeNs tr = ro_count_ > 0 ? ro_[ro_head_].t_rx : kNever;
  const hal::TimeNs limit = next_trigger_t_ < tr ? next_trigger_t_ : tr;
  // The samples' times increase: the first one after the limit by bisection
  // (ties: classical first).
  const ClassicalTruth* first = block_.data() + block_pos_;
  const ClassicalTruth* last = block_.data() + block_size_;
  const ClassicalTruth* end =
      std::upper_bound(first, last, limit, [](hal::TimeNs t, const ClassicalTruth& ct) { return t < ct.t; });
  return std::span<const ClassicalTruth>(first, static_cast<std::size_t>(end - first));
}

void Scenario::consume_classical(std::size_t n) {
  if (n == 0) return;
  block_pos_ += n;
  last_classical_ = &block_[block_pos_ - 1];
  clock_.advance_to(last_classical_->t);
}

bool Scenario::next(hal::InputEvent& out) {
  while (block_pos_ == block_size_ && more_to_schedule()) fill_block();
  const hal::TimeNs tc = block_pos_ < block_size_ ? block_[block_pos_].t : kNever;
  const hal::TimeNs tt = next_trigger_t_;
  const hal::TimeNs tr = ro_count_ > 0 ? ro_[ro_head_].t_rx : kNever;
  if (tc <= tt && tc <= tr) {
    if (tc == kNever) return false;
    const ClassicalTruth& ct = block_[block_pos_++];
    out.kind = hal::InputEvent::Kind::Classical;
    out.classical.t = ct.t_stamp;
    out.classical.accel = ct.accel;
    out.classical.seq = ct.seq;
    out.classical.status = ct.status;
    out.classical.time_source = hal::TimeSource::Simulated;
    last_classical_ = &ct;
    clock_.advance_to(ct.t);
  } else if (tt <= tr) {
    out.kind = hal::InputEvent::Kind::Trigger;
    out.trigger.t = tt;
    out.trigger.seq = next_trigger_++;
    out.trigger.time_source = hal::TimeSource::Simulated;
    next_trigger_t_ = next_trigger_ < n_shots_ ? trigger_time(next_trigger_) : kNever;
    clock_.advance_to(tt);
  } else {
    out.kind = hal::InputEvent::Kind::Readout;
    out.readout = ro_[ro_head_];
    ro_head_ = ro_head_ + 1 == ro_.size() ? 0 : ro_head_ + 1;
    --ro_count_;
    clock_.advance_to(tr);
  }
  return true;
}

}  // namespace qfusion::sim
