#include "event_gen.hpp"

#include <algorithm>
#include <cmath>

#include "fringe_ref.hpp"
#include "rng.hpp"

namespace qfusion::testsupport {
namespace {

struct Keyed {
  hal::TimeNs key = 0;
  int tie = 0;  // classical < trigger < readout at equal keys
  std::uint64_t order = 0;
  hal::InputEvent ev{};
};

double t_rel_s(const GenConfig& cfg, hal::TimeNs t) {
  return static_cast<double>(t - cfg.t_start_ns) * 1e-9;
}

}  // namespace

double gen_scale(const GenConfig& cfg) {
  return 4.0 * kPi / cfg.wavelength_m * cfg.half_T_s * cfg.half_T_s;
}

double truth_accel(const GenConfig& cfg, hal::TimeNs t) {
  const double x = t_rel_s(cfg, t);
  return cfg.a0 + cfg.ramp * x + cfg.amp * std::sin(kTwoPi * cfg.freq_hz * x);
}

double truth_window(const GenConfig& cfg, hal::TimeNs t0) {
  // Composite Simpson on [0, T] and [T, 2T] separately (g is smooth on each),
  // 64 intervals each: exact for the ramp, ~1e-16 relative for the sine.
  const double T = cfg.half_T_s;
  const int m = 64;
  const double h = T / m;
  const double base = t_rel_s(cfg, t0);
  auto a_at = [&](double tau) {
    const double x = base + tau;
    return cfg.a0 + cfg.ramp * x + cfg.amp * std::sin(kTwoPi * cfg.freq_hz * x);
  };
  double sum = 0.0;
  for (int half = 0; half < 2; ++half) {
    const double start = half * T;
    double s = 0.0;
    for (int i = 0; i <= m; ++i) {
      const double tau = start + i * h;
      const double g = half == 0 ? tau : 2.0 * T - tau;
      const double w = (i == 0 || i == m) ? 1.0 : (i % 2 == 1 ? 4.0 : 2.0);
      s += w * g * a_at(tau);
    }
    sum += s * h / 3.0;
  }
  return sum / (T * T);
}

std::int64_t sample_index(const GenConfig& cfg, hal::TimeNs t) {
  const hal::TimeNs dt = to_ns(1.0 / cfg.classical_rate_hz);
  return (t - cfg.t_start_ns) / dt;
}

hal::InputEvent ev_classical(hal::TimeNs t, double accel, std::uint32_t seq, std::uint8_t status) {
  hal::InputEvent ev{};
  ev.kind = hal::InputEvent::Kind::Classical;
  ev.classical.t = t;
  ev.classical.accel = accel;
  ev.classical.seq = seq;
  ev.classical.status = status;
  return ev;
}

hal::InputEvent ev_trigger(hal::TimeNs t, std::uint32_t seq) {
  hal::InputEvent ev{};
  ev.kind = hal::InputEvent::Kind::Trigger;
  ev.trigger.t = t;
  ev.trigger.seq = seq;
  return ev;
}

hal::InputEvent ev_readout(hal::TimeNs t_rx, std::uint32_t seq, std::uint8_t channel, double signal,
                           double atoms) {
  hal::InputEvent ev{};
  ev.kind = hal::InputEvent::Kind::Readout;
  ev.readout.t_rx = t_rx;
  ev.readout.seq = seq;
  ev.readout.channel = channel;
  ev.readout.signal = signal;
  ev.readout.atoms = atoms;
  return ev;
}


Generated generate(const GenConfig& cfg) {
  Generated g;
  Rng rng(cfg.seed);
  Rng fault_rng(cfg.seed ^ 0x9e3779b97f4a7c15ull);
  std::vector<Keyed> out;
  std::uint64_t order = 0;
  auto emit = [&](hal::TimeNs key, int tie, const hal::InputEvent& ev) {
    out.push_back(Keyed{key, tie, order++, ev});
  };

  const hal::TimeNs dt = to_ns(1.0 / cfg.classical_rate_hz);
  const hal::TimeNs end = cfg.t_start_ns + to_ns(cfg.duration_s);
  const auto n_samples = static_cast<std::size_t>((end - cfg.t_start_ns + dt - 1) / dt);
  const hal::TimeNs two_T = to_ns(2.0 * cfg.half_T_s);
  const double scale = gen_scale(cfg);

  // Shot schedule first, so classical faults can keep clear of the windows.
  std::vector<hal::TimeNs> trig_t;
  for (int j = 0;; ++j) {
    const double s = cfg.first_shot_s + j * cfg.shot_period_s;
    if (s + cfg.tail_s > cfg.duration_s) break;
    trig_t.push_back(cfg.t_start_ns + to_ns(s));
  }
  std::vector<bool> protect(n_samples, false);
  for (hal::TimeNs t : trig_t) {
    const std::int64_t k0 = sample_index(cfg, t);
    const std::int64_t k1 = sample_index(cfg, t + two_T) + 1;
    for (std::int64_t k = k0 - cfg.fault_guard_samples; k <= k1 + cfg.fault_guard_samples; ++k) {
      if (k >= 0 && k < static_cast<std::int64_t>(n_samples)) protect[static_cast<std::size_t>(k)] = true;
    }
  }

  // Classical stream.
  const double phi = std::exp(-static_cast<double>(dt) * 1e-9 / cfg.gm_tau_s);
  const double gm_step = cfg.gm_sigma * std::sqrt(1.0 - phi * phi);
  double b_gm = cfg.gm_sigma * rng.normal();
  std::uint32_t seq = cfg.classical_seq0;
  bool prev_fault = true;  // no fault on the first sample
  bool nonfinite_nan = true;
  const FaultRates& f = cfg.faults;
  g.sample_t.resize(n_samples);
  g.sample_truth.resize(n_samples);
  g.sample_bias.resize(n_samples);
  g.sample_faulty.assign(n_samples, false);
  for (std::size_t k = 0; k < n_samples; ++k) {
    const hal::TimeNs t = cfg.t_start_ns + static_cast<hal::TimeNs>(k) * dt;
    if (k > 0) b_gm = phi * b_gm + gm_step * rng.normal();
    const double a = truth_accel(cfg, t);
    const double bias = cfg.bias_const + b_gm;
    const double meas = (1.0 + cfg.scale_factor) * a + bias + cfg.classical_sigma * rng.normal();
    g.sample_t[k] = t;
    g.sample_truth[k] = a;
    g.sample_bias[k] = bias;

    hal::InputEvent ev = ev_classical(t, meas, seq);
    bool fault = false;
    if (!prev_fault && !protect[k]) {
      double u = fault_rng.uniform();
      if ((u -= f.classical_nonfinite) < 0.0) {
        ev.classical.accel = nonfinite_nan ? std::numeric_limits<double>::quiet_NaN()
                                           : (k % 4 == 0 ? -1.0 : 1.0) * std::numeric_limits<double>::infinity();
        nonfinite_nan = !nonfinite_nan;
        ++g.injected.classical_nonfinite;
        fault = true;
      } else if ((u -= f.classical_range) < 0.0) {
        ev.classical.accel = (k % 2 == 0 ? 1.0 : -1.0) * cfg.range_fault_value;
        ++g.injected.classical_range;
        fault = true;
      } else if ((u -= f.classical_backwards) < 0.0) {
        ev.classical.t = t - dt - 1'000'000;  // before the previous sample
        ++g.injected.classical_backwards;
        fault = true;
      } else if ((u -= f.classical_saturated) < 0.0) {
        ev.classical.status = hal::classical_status::kSaturated;
        ++g.injected.classical_saturated;
        fault = true;
      } else if ((u -= f.classical_seq_skip) < 0.0) {
        ++seq;
        ev.classical.seq = seq;
        ++g.injected.classical_seq_skips;
      }
    }
    g.sample_faulty[k] = fault;
    prev_fault = fault;
    emit(t, 0, ev);
    ++g.injected.classical_events;
    ++seq;
  }

  // Shots.
  bool bad_nan = true;
  for (std::size_t j = 0; j < trig_t.size(); ++j) {
    const hal::TimeNs t = trig_t[j];
    const auto sq = static_cast<std::uint32_t>(cfg.shot_seq0 + j);
    ShotTruth st;
    st.seq = sq;
    st.t = t;
    st.a_window = truth_window(cfg, t);
    const std::int64_t kc = sample_index(cfg, t + two_T / 2);
    st.bias = g.sample_bias[static_cast<std::size_t>(std::clamp<std::int64_t>(kc, 0, static_cast<std::int64_t>(n_samples) - 1))];
    for (int c = 0; c < cfg.channels; ++c) {
      st.a_shot[c] = st.a_window + cfg.quantum_accel_sigma * rng.normal();
      st.signal[c] = cfg.offset + cfg.contrast * std::sin(scale * st.a_shot[c] + cfg.phi0[c]);
    }
    emit(t, 1, ev_trigger(t, sq));
    ++g.injected.trigger_events;
    ++g.injected.triggers_normal;

    double u = fault_rng.uniform();
    enum class F { None, Glitch, Backwards, Missing, Late, Duplicate, NoTrigger, BadChannel, BadSignal };
    F kind = F::None;
    const double rates[] = {f.trigger_glitch, f.trigger_backwards, f.readout_missing, f.readout_late,
                            f.readout_duplicate, f.readout_no_trigger, f.readout_bad_channel,
                            f.readout_bad_signal};
    const F kinds[] = {F::Glitch, F::Backwards, F::Missing, F::Late, F::Duplicate, F::NoTrigger,
                       F::BadChannel, F::BadSignal};
    for (std::size_t i = 0; i < 8; ++i) {
      if ((u -= rates[i]) < 0.0) {
        kind = kinds[i];
        break;
      }
    }

    if (kind == F::Glitch) {
      emit(t + 50'000'000, 1, ev_trigger(t + 50'000'000, 0x80000000u | sq));
      ++g.injected.trigger_events;
      ++g.injected.trigger_glitches;
    } else if (kind == F::Backwards) {
      emit(t + 100'000'000, 1, ev_trigger(t - 300'000'000, 0xC0000000u | sq));
      ++g.injected.trigger_events;
      ++g.injected.trigger_backwards;
    }

    st.missing = kind == F::Missing;
    st.late = kind == F::Late;
    st.bad_signal = kind == F::BadSignal;
    st.duplicate = kind == F::Duplicate;
    if (!st.missing) {
      for (int c = 0; c < cfg.channels; ++c) {
        hal::TimeNs t_rx = t + two_T + to_ns(cfg.readout_latency_s) + c * 1'000'000;
        if (st.late) t_rx = t + to_ns(cfg.late_delay_s) + c * 1'000'000;
        double sig = st.signal[c];
        if (st.bad_signal && c == 0) {
          sig = bad_nan ? std::numeric_limits<double>::quiet_NaN() : 1.7;
          bad_nan = !bad_nan;
        }
        const auto ch = static_cast<std::uint8_t>(c);
        emit(t_rx, 2, ev_readout(t_rx, sq, ch, sig, cfg.atoms));
        ++g.injected.readout_events;
        if (st.late) {
          ++g.injected.readouts_late;
        } else {
          ++g.injected.readouts_in_time;
        }
        if (st.duplicate && c == 0) {
          emit(t_rx + 1'000'000, 2, ev_readout(t_rx + 1'000'000, sq, ch, sig, cfg.atoms));
          ++g.injected.readout_events;
          ++g.injected.readouts_duplicate;
        }
      }
    }
    if (kind == F::NoTrigger) {
      const hal::TimeNs tr = t + 100'000'000;
      emit(tr, 2, ev_readout(tr, 0x40000000u | sq, 0, 0.1, cfg.atoms));
      ++g.injected.readout_events;
      ++g.injected.readouts_no_trigger;
    } else if (kind == F::BadChannel) {
      const hal::TimeNs tr = t + two_T + to_ns(cfg.readout_latency_s) + 3'000'000;
      emit(tr, 2, ev_readout(tr, sq, 7, 0.1, cfg.atoms));
      ++g.injected.readout_events;
      ++g.injected.readouts_bad_channel;
    }
    st.readout_sent = !st.missing && !st.late;
    if (st.missing) ++g.injected.shots_missing;
    if (st.late) ++g.injected.shots_late;
    if (st.bad_signal) ++g.injected.shots_bad_signal;
    if (st.readout_sent && !st.bad_signal) ++g.injected.shots_good;
    g.shots.push_back(st);
  }

  std::stable_sort(out.begin(), out.end(), [](const Keyed& a, const Keyed& b) {
    if (a.key != b.key) return a.key < b.key;
    if (a.tie != b.tie) return a.tie < b.tie;
    return a.order < b.order;
  });
  g.events.reserve(out.size());
  for (const Keyed& k : out) g.events.push_back(k.ev);
  return g;
}

}  // namespace qfusion::testsupport
