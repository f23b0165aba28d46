#include "fault_script.hpp"

#include <algorithm>
#include <limits>

namespace qfusion::testsupport {
namespace {

// Segment starts [s after t_start]; faults keep >= 1 s from the next segment
// so every reaction (a shot closes up to readout_timeout_s after its trigger)
// is counted in its own segment.
constexpr double kSegmentT0[kSegments + 1] = {0.0,   40.0,  55.0,  85.0,  100.0, 110.0, 120.0, 180.0,
                                              210.0, 250.0, 262.0, 274.0, 286.0, 298.0, 330.0};

constexpr double kSpikeSize = 1.0;       // > kScriptMaxJump, < range
constexpr int kSpikeEvery = 37;          // samples between spikes (never two in a row)
constexpr double kStepSize = 0.3;        // > kScriptMaxJump
constexpr double kSmallStepSize = 0.02;  // < kScriptMaxJump, >> the shot noise (6e-4 m/s^2)
constexpr int kStuckRun = 40;            // identical readings per stuck run
constexpr int kBadEvery = 41;            // samples between NaN / range readings
constexpr double kRangeValue = 5000.0;   // > classical.range (2000)
constexpr double kContrast = 0.6;
constexpr double kLateDelay = 0.7;       // s after the trigger: > max_readout_latency_s (0.5)
constexpr double kBeyond = 1.2;          // |S| > C + 5 sigma_S, < 1.5

bool in(double t, double a, double b) { return t >= a && t < b; }

struct Keyed {
  hal::TimeNs t;
  hal::InputEvent ev;
};

}  // namespace

const char* to_string(Segment s) {
  switch (s) {
    case Segment::WarmUp: return "warm-up";
    case Segment::Spike: return "spike";
    case Segment::Step: return "step";
    case Segment::Stuck: return "stuck";
    case Segment::NonFinite: return "non-finite";
    case Segment::Range: return "range";
    case Segment::SmallStep: return "small step (re-acquisition)";
    case Segment::BusOff: return "bus-off";
    case Segment::Contrast: return "contrast loss";
    case Segment::Late: return "late readouts";
    case Segment::Missing: return "missing readouts";
    case Segment::Duplicate: return "duplicate readouts";
    case Segment::Beyond: return "beyond-the-fringe readouts";
    case Segment::Tail: return "tail";
    case Segment::kCount: break;
  }
  return "?";
}

ScriptedStream scripted_fault_stream(GenConfig base) {
  base.duration_s = kSegmentT0[kSegments];
  base.faults = FaultRates{};
  const Generated gen = generate(base);
  const hal::TimeNs t0 = base.t_start_ns;
  auto rel = [&](hal::TimeNs t) { return static_cast<double>(t - t0) * 1e-9; };
  const hal::TimeNs dt = to_ns(1.0 / base.classical_rate_hz);

  ScriptedStream out;
  ScriptedCounts& n = out.injected;
  // Trigger time of every shot, by shot index (seq - shot_seq0).
  std::vector<double> trig_s;
  for (const hal::InputEvent& e : gen.events) {
    if (e.kind == hal::InputEvent::Kind::Trigger) trig_s.push_back(rel(e.trigger.t));
  }
  auto shot_index = [&](std::uint32_t seq) { return static_cast<std::size_t>(seq - base.shot_seq0); };

  std::vector<Keyed> ev;
  ev.reserve(gen.events.size() + 64);
  auto emit = [&](const hal::InputEvent& e) { ev.push_back(Keyed{event_time(e), e}); };

  int stuck_left = 0;
  double stuck_value = 0.0;
  const double stuck_starts[] = {87.0, 91.0, 95.0};
  std::size_t next_stuck = 0;
  int bad_kind = 0;
  for (hal::InputEvent e : gen.events) {
    const double t = rel(event_time(e));
    if (e.kind == hal::InputEvent::Kind::Classical) {
      if (in(t, 182.0, 194.0)) continue;  // bus off
      const std::int64_t k = (e.classical.t - t0) / dt;
      double& a = e.classical.accel;
      if (in(t, 60.0, 72.0)) a += kStepSize;
      if (in(t, 122.0, 150.0)) a += kSmallStepSize;
      if (in(t, 41.0, 53.0) && k % kSpikeEvery == 0) {
        a += (n.spikes % 2 == 0) ? kSpikeSize : -kSpikeSize;
        ++n.spikes;
      }
      if (next_stuck < 3 && t >= stuck_starts[next_stuck]) {
        ++next_stuck;
        stuck_left = kStuckRun;
        stuck_value = a;
        n.stuck_flagged += kStuckRun - (kScriptStuckSamples - 1);  // from the 20th identical reading on
      }
      if (stuck_left > 0) {
        a = stuck_value;
        --stuck_left;
      }
      if (in(t, 101.0, 108.0) && k % kBadEvery == 0) {
        const double inf = std::numeric_limits<double>::infinity();
        a = n.nonfinite % 3 == 0 ? std::numeric_limits<double>::quiet_NaN() : (n.nonfinite % 3 == 1 ? inf : -inf);
        ++n.nonfinite;
      }
      if (in(t, 111.0, 118.0) && k % kBadEvery == 0) {
        a = n.range % 2 == 0 ? kRangeValue : -kRangeValue;
        ++n.range;
      }
      emit(e);
      continue;
    }
    if (e.kind == hal::InputEvent::Kind::Trigger) {
      if (in(t, 182.0, 194.0)) ++n.bus_off_triggers;
      emit(e);
      continue;
    }
    // Readouts, by their shot's trigger time.
    if (in(t, 182.0, 194.0)) continue;  // bus off
    const std::size_t j = shot_index(e.readout.seq);
    const double ts = trig_s[j];
    const bool third = j % 3 == 0;
    const bool first_channel = e.readout.channel == 0;
    hal::ShotReadout& r = e.readout;
    if (in(ts, 212.0, 242.0)) {
      r.signal = base.offset + kContrast * (r.signal - base.offset);
      n.contrast_shots += first_channel ? 1 : 0;
    }
    if (third && in(ts, 251.0, 260.0)) {
      r.t_rx = t0 + to_ns(ts + kLateDelay) + r.channel * 1'000'000;
      ++n.late_readouts;
      n.late_shots += first_channel ? 1 : 0;
    }
    if (third && in(ts, 263.0, 272.0)) {
      n.missing_shots += first_channel ? 1 : 0;
      continue;
    }
    if (third && in(ts, 287.0, 296.0)) {
      if (first_channel) {
        ++n.beyond_shots;
        ++bad_kind;
      }
      r.signal = bad_kind % 3 == 1 ? kBeyond : (bad_kind % 3 == 2 ? -kBeyond : std::numeric_limits<double>::quiet_NaN());
    }
    emit(e);
    if (third && in(ts, 275.0, 284.0)) {
      hal::InputEvent copy = e;
      copy.readout.t_rx += 1'000'000;
      emit(copy);
      ++n.duplicate_readouts;
    }
  }
  // Late readouts and copies move in time; ties keep the generator's order.
  std::stable_sort(ev.begin(), ev.end(), [](const Keyed& a, const Keyed& b) { return a.t < b.t; });
  out.events.reserve(ev.size());
  for (const Keyed& k : ev) out.events.push_back(k.ev);

  std::size_t i = 0;
  for (int s = 0; s <= kSegments; ++s) {
    out.segment_t0_s[s] = kSegmentT0[s];
    const hal::TimeNs start = t0 + to_ns(kSegmentT0[s]);
    while (i < out.events.size() && event_time(out.events[i]) < start) ++i;
    out.segment_begin[s] = s == kSegments ? out.events.size() : i;
  }
  return out;
}

}  // namespace qfusion::testsupport
