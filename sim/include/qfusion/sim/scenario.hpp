// The simulated backend: one scenario run merging the truth profile, the
// classical sensor and the atom sensor into HAL input events in timestamp
// order (ties: classical, then trigger, then readout), with the truth behind
// every event exposed alongside.
//
// Time layout (all integer ns from t_start):
//   classical sample k   t_start + k * period            (k = 0 .. floor(D / period))
//   trigger n            t_start + n * P + offset         (P = shot period)
//   shot window n        [trigger, trigger + 2T]
//   readout(s) n         trigger + 2T + latency           (channel 0 then 1)
// A shot is part of the run when its readout is no later than t_start + D,
// so every trigger has its readouts.
//
// Cost: the truth is advanced in blocks of up to kBlock classical samples (one
// virtual call per block, the atom-window nodes merged in), every buffer is
// sized at construction, and next() neither allocates nor dispatches.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "qfusion/core/config.hpp"
#include "qfusion/hal/events.hpp"
#include "qfusion/hal/interfaces.hpp"
#include "qfusion/sim/atom_sensor.hpp"
#include "qfusion/sim/classical_sensor.hpp"
#include "qfusion/sim/clock.hpp"
#include "qfusion/sim/truth.hpp"

namespace qfusion::sim {

struct ScenarioConfig {
  std::uint64_t seed = 1;        // campaign seed
  std::uint64_t run_index = 0;   // run of the campaign (Monte Carlo index)
  double duration_s = 1000.0;    // D
  hal::TimeNs t_start_ns = 0;    // time of the first classical sample
  GaussMarkovTruthConfig truth{};
  ClassicalSensorConfig classical{};
  AtomSensorConfig atom{};
};

// Validation result: ok, or the offending field, its allowed range and value.
struct ScenarioError {
  bool ok = true;
  const char* field = "";
  const char* rule = "";
  double value = 0.0;
};

ScenarioError validate(const ScenarioConfig& cfg);

// The engine configuration matching the scenario: `base` (the method: mode,
// resolver, filter tuning...) with every sensor-describing field taken from
// the scenario: the atom config and quantum-noise config verbatim (model,
// sigma choice, channels, phi0s, contrast, offset, detection sigma, N), the
// classical rate, white sigma (with the quantisation variance added), range,
// group delay (of its anti-aliasing filter), the Gauss-Markov bias sigma and
// tau, and max_gap_s raised to two periods if it was shorter.
core::EngineConfig engine_config(const ScenarioConfig& cfg, core::EngineConfig base = {});

// Truth behind one classical sample.
struct ClassicalTruth {
  hal::TimeNs t = 0;        // when the sample was taken (the truth's time)
  hal::TimeNs t_stamp = 0;  // the time it is stamped with (t unless jittered)
  std::uint32_t seq = 0;
  double a = 0.0;         // true specific force
  double a_sensed = 0.0;  // what the sensor sampled: a, or a through its anti-aliasing filter
  double jerk = 0.0;
  double v = 0.0;         // true velocity
  double p = 0.0;         // true position
  double bias = 0.0;      // b_const + b_gm
  double accel = 0.0;     // the reading a_c
  std::uint8_t status = 0;
};

class Scenario final : public hal::EventSource {
 public:
  static constexpr std::size_t kBlock = ClassicalSensor::kBatch;  // classical samples per truth block (256)
  static constexpr std::size_t kShotHistory = 64;   // shot truths kept for lookup by seq

  // The paper's band-limited Gaussian truth (GaussMarkovTruth, cfg.truth).
  // Throws std::invalid_argument if validate(cfg) fails.
  explicit Scenario(const ScenarioConfig& cfg);
  // Any other truth profile, starting at cfg.t_start_ns.
  Scenario(const ScenarioConfig& cfg, std::unique_ptr<TruthProfile> truth);

  bool next(hal::InputEvent& out) override;

  // Fast path for runners that feed classical samples straight to the
  // engine: the classical samples next() would return next, before any
  // trigger or readout, as a span of the current block (empty when another
  // event is due first or the run is over). consume_classical(n) then
  // marks the first n of them as emitted, exactly as n calls of next()
  // would (last_classical(), the clock).
  std::span<const ClassicalTruth> classical_run();
  void consume_classical(std::size_t n);

  // Truth of the classical sample emitted last.
  const ClassicalTruth& last_classical() const { return *last_classical_; }
  // Truth of shot seq, or nullptr if it has not been simulated yet or is older
  // than the last kShotHistory shots. Shots are simulated when their window
  // ends, before their readouts are emitted.
  const ShotTruth* shot_truth(std::uint32_t seq) const;

  const hal::Clock& clock() const { return clock_; }
  const ScenarioConfig& config() const { return cfg_; }
  const AtomSensor& atom_sensor() const { return atom_; }
  const ClassicalSensor& classical_sensor() const { return classical_; }
  const AntiAliasFilter& anti_alias() const { return aa_; }
  const TruthProfile& truth() const { return *truth_; }

  hal::TimeNs t_start() const { return t_start_; }
  hal::TimeNs t_end() const { return t_end_; }
  hal::TimeNs classical_period_ns() const { return period_ns_; }
  hal::TimeNs two_T_ns() const { return two_T_ns_; }
  std::uint64_t classical_total() const { return n_classical_; }
  std::uint32_t shots_total() const { return n_shots_; }
  hal::TimeNs trigger_time(std::uint32_t shot) const {
    return t_start_ + static_cast<hal::TimeNs>(shot) * shot_period_ns_ + trigger_offset_ns_;
  }
  // Fraction of the run emitted so far, by time.
  double progress() const;

 private:
  void fill_block();
  void finish_window();
  void schedule_node_time();
  bool more_to_schedule() const { return sched_classical_ < n_classical_ || sched_shot_ < n_shots_; }

  ScenarioConfig cfg_{};
  std::unique_ptr<TruthProfile> truth_;
  ClassicalSensor classical_;
  AntiAliasFilter aa_;
  AtomSensor atom_;
  WindowQuadrature quad_{};
  VirtualClock clock_{};

  hal::TimeNs t_start_ = 0;
  hal::TimeNs t_end_ = 0;
  hal::TimeNs period_ns_ = 0;
  hal::TimeNs shot_period_ns_ = 0;
  hal::TimeNs trigger_offset_ns_ = 0;
  hal::TimeNs latency_ns_ = 0;
  hal::TimeNs two_T_ns_ = 0;
  std::uint64_t n_classical_ = 0;
  std::uint32_t n_shots_ = 0;
  int channels_ = 1;

  // Scheduling of truth evaluation points (classical instants and window nodes).
  std::uint64_t sched_classical_ = 0;
  std::uint32_t sched_shot_ = 0;
  int sched_node_ = 0;
  hal::TimeNs next_tc_ = 0;       // time of classical sample sched_classical_ (or never)
  hal::TimeNs next_tn_ = 0;       // time of node sched_node_ of shot sched_shot_ (or never)
  hal::TimeNs next_trigger_t_ = 0;
  // Timestamp jitter of the classical samples.
  Xoshiro256pp jitter_rng_;
  double jitter_ns_ = 0.0;
  // Window being integrated.
  std::uint32_t proc_shot_ = 0;
  double window_acc_ = 0.0;
  double bias_at_trigger_ = 0.0;

  // Truth block.
  static constexpr std::size_t kMaxPoints = kBlock + 2 * (WindowQuadrature::kMaxSubsteps + 1);
  std::array<hal::TimeNs, kMaxPoints> pt_time_{};
  std::array<TruthPoint, kMaxPoints> pt_truth_{};
  std::array<ClassicalTruth, kBlock> block_{};
  std::array<std::uint16_t, kMaxPoints> node_pt_{};         // points that are window nodes
  std::array<std::uint16_t, kMaxPoints> node_ci_{};         // classical samples before each
  std::array<std::int16_t, kMaxPoints> node_id_{};          // which node of its window each is
  std::size_t block_size_ = 0;
  std::size_t block_pos_ = 0;

  // Readouts waiting for their arrival time (FIFO ring, sized at construction).
  std::vector<hal::ShotReadout> ro_;
  std::size_t ro_head_ = 0;
  std::size_t ro_count_ = 0;

  std::array<ShotTruth, kShotHistory> shots_{};
  std::uint32_t next_trigger_ = 0;

  ClassicalTruth last_held_{};  // a copy of the last emitted sample, kept across block refills
  const ClassicalTruth* last_classical_ = &last_held_;
};

}  // namespace qfusion::sim
