// Fault injection for the simulated backend (docs/faults.md).
//
// A FaultInjector wraps a Scenario (an hal::EventSource) and corrupts its
// event stream the way a broken sensor, bus or clock would: every fault is
// named, parameterised by a spec string, combinable with the others, and
// drives its randomness from its own stream derive_seed(seed, run, 100 + i),
// so a seed gives the same faulty stream whatever else runs.
//
// Spec syntax:  NAME@key=value,key=value   (keys: t, dur, rate, size)
//   t     start, seconds after the run start (default 0)
//   dur   duration [s] (default: the kind's default; "inf" = to the end);
//         for the drifts, the length of the ramp (the drifted value stays after it)
//   rate  probability per event, or events per second for spurious triggers
//   size  magnitude, in the kind's unit (see kind_info()).
// Several specs combine: "a@t=1;b@t=5" or one --fault option per spec.
#pragma once

#include <cstdint>
#include <deque>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "qfusion/hal/events.hpp"
#include "qfusion/hal/interfaces.hpp"
#include "qfusion/sim/rng.hpp"
#include "qfusion/sim/scenario.hpp"

namespace qfusion::sim {

enum class FaultKind : std::uint8_t {
  ClassicalLoss,       // each sample dropped with probability rate
  ClassicalBurstLoss,  // every sample in [t, t + dur] dropped
  ClassicalDuplicate,  // each sample sent twice with probability rate
  ClassicalReorder,    // each sample swapped with the next with probability rate
  ClassicalStuck,      // the reading frozen at its value at t (seq still counts)
  ClassicalSpike,      // +-size added to a sample with probability rate
  ClassicalSaturation, // |reading| clipped to size, status kSaturated
  ClassicalBiasStep,   // +size added to every reading from t
  ClassicalScaleStep,  // + size * a_true added to every reading from t
  TriggerMissing,      // trigger edge dropped with probability rate
  TriggerSpurious,     // extra edges at `rate` per second (no readout carries their seq)
  TriggerJitter,       // trigger stamp moved by U(-size, +size) seconds
  ReadoutMissing,      // readout dropped with probability rate
  ReadoutLate,         // readout delivered size seconds late (probability rate)
  ReadoutRange,        // signal replaced by +-size (outside the fringe)
  ReadoutNan,          // signal replaced by NaN (probability rate)
  AtomCollapse,        // atom number times size, projection noise of the smaller N added
  ContrastLoss,        // fringe contrast times size: S' = offset + size (S - offset)
  ContrastDrift,       // contrast c ramps 1 -> size over [t, t + dur], then stays: S' = offset + c (S - offset)
  OffsetDrift,         // offset o ramps 0 -> size over [t, t + dur], then stays: S' = S + o
  TimeBackwards,       // every stamp in [t, t + dur] moved back by size seconds
  BusOff,              // no CAN frames (classical, readouts) in [t, t + dur]
  kCount
};

struct FaultKindInfo {
  const char* name;       // spec name, e.g. "classical.burst_loss"
  const char* size_unit;  // what size means ("" = unused)
  double dur_s;           // default duration (inf = permanent)
  double rate;            // default rate (0 = unused)
  double size;            // default size
  bool transient;         // false: the fault has no end (a step)
};
const FaultKindInfo& kind_info(FaultKind k);

struct FaultSpec {
  FaultKind kind = FaultKind::ClassicalLoss;
  double t_s = 0.0;
  double dur_s = 0.0;
  double rate = 0.0;
  double size = 0.0;
  bool active(double t_rel_s) const { return t_rel_s >= t_s && t_rel_s <= t_s + dur_s; }
  double end_s() const { return t_s + dur_s; }
  // A drift's ramp at t_rel: 0 before t, (t_rel - t) / dur on the ramp, 1 after it.
  double ramp(double t_rel_s) const {
    if (t_rel_s <= t_s) return 0.0;
    const double x = (t_rel_s - t_s) / dur_s;
    return x < 1.0 ? x : 1.0;
  }
};

// The defaults of a kind (its info's dur, rate and size, t = 0).
FaultSpec default_spec(FaultKind k);

struct FaultParse {
  bool ok = false;
  std::vector<FaultSpec> faults;
  std::string error;  // what is wrong, naming the spec and the key
};
// Parses one spec or several separated by ';'.
FaultParse parse_faults(std::string_view text);
// The canonical spec string of a fault (parse_faults(to_spec(f)) gives f back).
std::string to_spec(const FaultSpec& f);

// What the injector did, per fault (in spec order).
struct FaultActivity {
  std::uint64_t touched = 0;  // events dropped, altered, duplicated, delayed or inserted
};

class FaultInjector final : public hal::EventSource {
 public:
  // Seq numbers of spurious triggers: no readout carries them.
  static constexpr std::uint32_t kSpuriousSeqBase = 0x80000000u;

  FaultInjector(Scenario& scenario, std::span<const FaultSpec> faults);

  bool next(hal::InputEvent& out) override;

  const std::vector<FaultSpec>& faults() const { return faults_; }
  const std::vector<FaultActivity>& activity() const { return activity_; }
  Scenario& scenario() { return sc_; }
  // Truth of the classical sample with this seq, if among the last kTruthRing
  // pulled from the scenario (faults change readings, not the truth).
  const ClassicalTruth* truth_of(std::uint32_t seq) const;

 private:
  struct Queued {
    hal::TimeNs at = 0;  // delivery time (the unfaulted event time)
    hal::InputEvent ev{};
  };

  static constexpr std::size_t kTruthRing = 4096;

  bool pull();  // one source event through the faults into ready_; false at the end
  void classical(hal::InputEvent& ev, hal::TimeNs at, double t_rel);
  void trigger(hal::InputEvent& ev, hal::TimeNs at, double t_rel);
  void readout(hal::InputEvent& ev, hal::TimeNs at, double t_rel);
  void stamp_backwards(hal::InputEvent& ev, double t_rel);
  void push_delayed(const Queued& q);
  double rel(hal::TimeNs t) const { return static_cast<double>(t - sc_.t_start()) * 1e-9; }
  bool hit(std::size_t i) { return rng_[i].uniform() < faults_[i].rate; }

  Scenario& sc_;
  std::vector<FaultSpec> faults_;
  std::vector<FaultActivity> activity_;
  std::vector<Xoshiro256pp> rng_;
  std::vector<double> stuck_value_;
  std::vector<bool> stuck_set_;
  std::deque<Queued> ready_;    // in delivery order
  std::deque<Queued> delayed_;  // late readouts and spurious triggers, sorted by `at`
  bool have_held_ = false;      // a classical sample held back to swap with the next
  Queued held_{};
  bool source_done_ = false;
  std::uint32_t spurious_seq_ = kSpuriousSeqBase;
  std::vector<ClassicalTruth> truth_ring_;
};

}  // namespace qfusion::sim
