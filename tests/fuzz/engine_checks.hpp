// Shared by fuzz_engine and fuzz_checkpoint: the event encoding, the
// configurations and the engine invariants (see fuzz_engine.cpp).
#pragma once

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>

#include "engine_helpers.hpp"
#include "fuzz_check.hpp"
#include "qfusion/core/engine.hpp"

namespace qfusion::fuzz {



class Bytes {
 public:
  Bytes(const std::uint8_t* p, std::size_t n) : p_(p), n_(n) {}
  bool empty() const { return n_ == 0; }
  std::uint64_t take(int bytes) {
    std::uint64_t v = 0;
    for (int i = 0; i < bytes; ++i) {
      if (n_ > 0) {
        v |= static_cast<std::uint64_t>(*p_) << (8 * i);
        ++p_;
        --n_;
      }
    }
    return v;
  }
  std::uint8_t u8() { return static_cast<std::uint8_t>(take(1)); }
  std::int16_t i16() { return static_cast<std::int16_t>(static_cast<std::uint16_t>(take(2))); }
  std::uint32_t u32() { return static_cast<std::uint32_t>(take(4)); }
  double f64() {
    const std::uint64_t bits = take(8);
    double d;
    std::memcpy(&d, &bits, sizeof d);
    return d;
  }
  std::int64_t i64() { return static_cast<std::int64_t>(take(8)); }

 private:
  const std::uint8_t* p_;
  std::size_t n_;
};

inline core::EngineConfig make_config(std::uint8_t sel) {
  core::EngineConfig c = (sel & 0x10u) ? core::paper_config() : core::EngineConfig{};
  c.mode = (sel & 0x01u) ? core::Mode::Paper : core::Mode::QFusion;
  c.atom.channels = (sel & 0x02u) ? 2 : 1;
  c.dual = (sel & 0x04u) ? core::DualCombine::Switch : core::DualCombine::Weighted;
  c.filter.estimate_scale_factor = (sel & 0x08u) != 0;
  return c;
}

class CheckingSink : public hal::OutputSink {
 public:
  void on_fused(const hal::FusedOutput& o) override {
    QF_FUZZ_CHECK(testsupport::all_finite(o), "non-finite FusedOutput field");
    QF_FUZZ_CHECK((o.flags & ~0xFFu) == 0, "undefined fused flag bit");  // hal::fused_flags: bits 0-7
    QF_FUZZ_CHECK(fused == 0 || o.t > last_fused_t, "fused outputs not in time order");
    QF_FUZZ_CHECK(o.accel_sigma >= 0.0, "negative accel sigma");
    last_fused_t = o.t;
    ++fused;
  }
  void on_shot(const hal::ShotStatus& s) override {
    QF_FUZZ_CHECK(testsupport::all_finite(s) && std::isfinite(s.margin), "non-finite ShotStatus field");
    QF_FUZZ_CHECK(static_cast<int>(s.decision) < static_cast<int>(hal::ShotDecision::kCount), "decision out of range");
    QF_FUZZ_CHECK(s.p_wrong >= 0.0 && s.p_wrong <= 1.0, "p_wrong outside [0, 1]");
    QF_FUZZ_CHECK(s.a_prior_sigma >= 0.0 && s.a_quantum_sigma >= 0.0 && s.bias_sigma >= 0.0, "negative sigma");
    QF_FUZZ_CHECK(s.branch >= -1 && s.branch <= 1, "branch out of range");
    QF_FUZZ_CHECK(s.channel_mask <= 3, "channel mask out of range");
    QF_FUZZ_CHECK(s.decision != hal::ShotDecision::Accepted || s.channel_mask != 0, "accepted shot used no channel");
    QF_FUZZ_CHECK(shots == 0 || s.t_trigger > last_shot_t, "shots not closed in trigger order");
    last_shot_t = s.t_trigger;
    ++shots;
  }
  std::uint64_t fused = 0;
  std::uint64_t shots = 0;
  hal::TimeNs last_fused_t = 0;
  hal::TimeNs last_shot_t = 0;
};

// Classical hold reasons added by the fault tests (issue 6 part 1), when this
// build has them: received = accepted + held_* + dropped_time either way.
template <class C>
std::uint64_t classical_held_extra(const C& c) {
  std::uint64_t s = 0;
  if constexpr (requires { c.classical_held_spike; }) s += c.classical_held_spike;
  if constexpr (requires { c.classical_held_stuck; }) s += c.classical_held_stuck;
  return s;
}

inline void check_engine(const core::Engine& e, const CheckingSink& sink, bool flushed, core::BiasFilter::Mat& last_P) {
  const core::EngineCounters& c = e.counters();
  QF_FUZZ_CHECK(c.events_unconfigured == 0, "a valid configuration counted unconfigured events");
  QF_FUZZ_CHECK(c.classical_received ==
                    c.classical_accepted + c.classical_held_nonfinite + c.classical_held_range +
                        classical_held_extra(c) + c.classical_dropped_time,
                "classical counters do not add up");
  QF_FUZZ_CHECK(c.classical_saturated <= c.classical_received - c.classical_dropped_time, "saturated above samples");
  QF_FUZZ_CHECK(c.triggers_received == c.triggers_accepted + c.trigger_glitches + c.triggers_dropped_time +
                                           c.triggers_overflow,
                "trigger counters do not add up");
  QF_FUZZ_CHECK(c.readouts_received == c.readouts_matched + c.readouts_no_trigger + c.readouts_duplicate +
                                           c.readouts_bad_channel + c.readouts_late,
                "readout counters do not add up");
  QF_FUZZ_CHECK(c.shots_total() <= c.triggers_accepted &&
                    c.triggers_accepted - c.shots_total() <= core::Engine::kMaxPendingShots,
                "shots and accepted triggers disagree");
  if (flushed) QF_FUZZ_CHECK(c.shots_total() == c.triggers_accepted, "open shots after flush()");
  QF_FUZZ_CHECK(sink.fused == c.classical_received - c.classical_dropped_time, "one output per kept sample");
  QF_FUZZ_CHECK(sink.shots == c.shots_total(), "one status per closed shot");

  const core::BiasFilter::Mat& P = e.filter().covariance();
  QF_FUZZ_CHECK(P.allFinite(), "non-finite covariance");
  QF_FUZZ_CHECK(std::isfinite(e.filter().bias()) && std::isfinite(e.filter().scale_factor()), "non-finite state");
  double scale = 0.0;
  for (int i = 0; i < 3; ++i) {
    QF_FUZZ_CHECK(P(i, i) >= 0.0, "negative covariance diagonal");
    for (int j = 0; j < 3; ++j) scale = std::fmax(scale, std::fabs(P(i, j)));
  }
  for (int i = 0; i < 3; ++i) {
    for (int j = i + 1; j < 3; ++j) {
      QF_FUZZ_CHECK(std::fabs(P(i, j) - P(j, i)) <= 1e-12 * scale, "covariance not symmetric");
    }
  }
  // P changes only when a shot is processed: decompose it only then.
  if (scale > 0.0 && P != last_P) {
    last_P = P;
    // Rounding in the Joseph update and the eigen solver is ~1e-16 of the
    // largest entry; -1e-9 leaves a wide margin and still catches a matrix
    // that has lost definiteness.
    const Eigen::SelfAdjointEigenSolver<core::BiasFilter::Mat> es(P, Eigen::EigenvaluesOnly);
    QF_FUZZ_CHECK(es.info() == Eigen::Success, "covariance eigen decomposition failed");
    QF_FUZZ_CHECK(es.eigenvalues().minCoeff() >= -1e-9 * scale, "covariance not positive semi-definite");
  }
}

inline hal::TimeNs add_sat(hal::TimeNs a, std::int64_t d) {
  hal::TimeNs r;
  if (__builtin_add_overflow(a, d, &r)) {
    return d > 0 ? std::numeric_limits<hal::TimeNs>::max() : std::numeric_limits<hal::TimeNs>::min();
  }
  return r;
}


// Decodes events from `in` (encoding in fuzz_engine.cpp) and feeds them to
// the engine, checking the invariants after each; then flush() and a last
// check. `now` is the time the first delta is taken from.
inline void run_events(core::Engine& engine, CheckingSink& sink, Bytes& in, hal::TimeNs now) {
  core::BiasFilter::Mat last_P = core::BiasFilter::Mat::Constant(-1.0);
  std::uint32_t classical_seq = 0, trigger_seq = 0;
  int events = 0;
  while (!in.empty() && events < 4096) {
    ++events;
    const std::uint8_t op = in.u8();
    const int kind = op & 0x03;
    if (kind == 3) {
      engine.flush();
      check_engine(engine, sink, true, last_P);
      continue;
    }
    now = (op & 0x04u) ? in.i64() : add_sat(now, static_cast<std::int64_t>(in.i16()) * 100'000);
    const double value = (op & 0x08u) ? in.f64() : static_cast<double>(in.i16()) * (kind == 2 ? 1.0 / 16384.0 : 1e-3);
    const auto src = static_cast<hal::TimeSource>((op >> 6) & 0x03u);
    if (kind == 0) {
      classical_seq = (op & 0x20u) ? in.u32() : classical_seq + in.u8();
      hal::ClassicalSample s;
      s.t = now;
      s.accel = value;
      s.seq = classical_seq;
      s.status = in.u8();
      s.time_source = src;
      engine.on_classical(s);
    } else if (kind == 1) {
      trigger_seq = (op & 0x20u) ? in.u32() : trigger_seq + in.u8();
      hal::ShotTrigger t;
      t.t = now;
      t.seq = trigger_seq;
      t.time_source = src;
      engine.on_trigger(t);
    } else {
      hal::ShotReadout r;
      r.t_rx = now;
      r.signal = value;
      r.atoms = (op & 0x10u) ? in.f64() : static_cast<double>(static_cast<std::uint16_t>(in.take(2)));
      r.seq = (op & 0x20u) ? in.u32() : trigger_seq - in.u8();
      r.channel = static_cast<std::uint8_t>(in.u8() & 0x03u);
      engine.on_readout(r);
    }
    check_engine(engine, sink, false, last_P);
  }
  engine.flush();
  check_engine(engine, sink, true, last_P);
}

}  // namespace qfusion::fuzz
