// The fusion engine: steps the classical prediction, the fringe resolver, the
// bias filter and the 1D navigation on HAL events, and publishes a FusedOutput
// per classical sample and a ShotStatus per shot to a sink.
//
// Inputs must arrive in timestamp order per stream (the backend's job); the
// engine counts and reacts to anything else. After construction it does not
// allocate, throw, or touch the OS: the same event sequence gives the same
// outputs, bit for bit.
#pragma once

#include <array>
#include <cstdint>

#include "qfusion/core/atom_model.hpp"
#include "qfusion/core/bias_filter.hpp"
#include "qfusion/core/checkpoint.hpp"
#include "qfusion/core/classical_window.hpp"
#include "qfusion/core/config.hpp"
#include "qfusion/core/counters.hpp"
#include "qfusion/core/fringe_resolver.hpp"
#include "qfusion/core/nav1d.hpp"
#include "qfusion/hal/events.hpp"
#include "qfusion/hal/interfaces.hpp"

namespace qfusion::core {

class Engine {
 public:
  static constexpr int kMaxPendingShots = 4;

  // An invalid configuration leaves the engine refusing every input (counted
  // in events_unconfigured); check validate(cfg) or configured() first.
  Engine(const EngineConfig& cfg, hal::OutputSink& sink);

  void on_classical(const hal::ClassicalSample& s);
  void on_trigger(const hal::ShotTrigger& trig);
  void on_readout(const hal::ShotReadout& r);
  void on_event(const hal::InputEvent& ev);

  // Closes every pending shot (end of a run or log): complete ones are
  // processed, incomplete ones end as MissingReadout.
  void flush();

  bool configured() const { return configured_; }
  const EngineConfig& config() const { return cfg_; }
  const EngineCounters& counters() const { return counters_; }
  const BiasFilter& filter() const { return filter_; }
  const Nav1D& nav() const { return nav_; }
  const AtomModel& atom_model(int channel) const { return models_[channel]; }
  const FringeResolver& resolver(int channel) const { return resolvers_[channel]; }

  // Restores a checkpointed filter state (bias, scale factor, covariance).
  void restore_filter(const BiasFilter::Vec& x, const BiasFilter::Mat& P);

  // Checkpoints (core/checkpoint.hpp). snapshot() fills everything except
  // wall_ns and sequence, which are the platform's.
  void snapshot(EngineSnapshot& out) const;
  // Same time base (a test, a replay): continues exactly as the engine the
  // snapshot came from, provided no shot was pending when it was taken.
  // Both return false and change nothing when the snapshot does not match
  // this engine's configuration (check_compatible) or it is unconfigured.
  bool restore(const EngineSnapshot& s);
  // After a restart, on a new time base: the estimates, covariance and last
  // fringe are restored, the covariance is propagated over outage_s with the
  // filter's own process model (the caller caps outage_s); the filter time
  // base, the streams and the navigation start afresh, and quantum aiding is
  // reported missing until a new shot is accepted.
  bool resume(const EngineSnapshot& s, double outage_s);

 private:
  struct PendingShot {
    bool used = false;
    hal::ShotTrigger trigger{};
    std::uint8_t readout_mask = 0;
    hal::ShotReadout readouts[kMaxChannels]{};
  };

  struct Prior {
    bool ok = false;
    double a_c_raw = 0.0;   // classical prediction before correction
    double var_c = 0.0;     // its noise variance
    double a_prior = 0.0;   // prior for the resolver
    double var_prior = 0.0;
  };

  // The last few closed shots, so a readout that comes after its shot closed
  // is counted as late (shot timed out) or duplicate (shot already used).
  struct ClosedShot {
    bool used = false;
    std::uint32_t seq = 0;
    bool timed_out = false;
  };
  static constexpr int kClosedMemory = 4;

  void remember_closed(std::uint32_t seq, bool timed_out);
  const ClosedShot* find_closed(std::uint32_t seq) const;
  void service_pending(hal::TimeNs now);
  bool shot_ready(const PendingShot& p) const;
  void process_shot(PendingShot& p);
  void close_missing(PendingShot& p);
  Prior make_prior(hal::TimeNs t0);
  Resolution resolve_channels(const PendingShot& p, const Prior& prior, std::uint8_t& used_mask) const;
  Resolution resolve_channel(const PendingShot& p, int ch, const Prior& prior) const;
  void publish_shot(const PendingShot& p, const Prior& prior, const Resolution& res,
                    std::uint8_t used_mask, double innovation);
  PendingShot* oldest_pending();
  void refresh_output_sigma();
  // Fault tests on a finite, in-range classical reading (docs/faults.md).
  enum class Suspect : std::uint8_t { None, Spike, Step, Stuck };
  Suspect classify_classical(const hal::ClassicalSample& s);
  void track_refusals(const PendingShot& p, const Prior& prior, const Resolution& res);
  bool search_bias(double& bias_out) const;

  EngineConfig cfg_;
  hal::OutputSink& sink_;
  bool configured_ = false;

  AtomModel models_[kMaxChannels]{};
  FringeResolver resolvers_[kMaxChannels]{};
  BiasFilter filter_{};
  Nav1D nav_{};
  ClassicalRing ring_{};
  EngineCounters counters_{};
  std::array<PendingShot, kMaxPendingShots> pending_{};
  int pending_count_ = 0;
  std::array<ClosedShot, kClosedMemory> closed_{};
  int closed_next_ = 0;

  // Timing in integer nanoseconds, derived once from the configuration.
  hal::TimeNs two_T_ns_ = 0;
  hal::TimeNs max_gap_ns_ = 0;
  hal::TimeNs readout_timeout_ns_ = 0;
  hal::TimeNs min_trigger_period_ns_ = 0;
  hal::TimeNs max_latency_ns_ = 0;
  hal::TimeNs aiding_timeout_ns_ = 0;

  // Classical stream state.
  bool have_classical_ = false;
  hal::TimeNs last_classical_t_ = 0;
  std::uint32_t last_classical_seq_ = 0;
  double last_classical_accel_ = 0.0;

  // Trigger stream state.
  bool have_trigger_ = false;
  hal::TimeNs last_trigger_t_ = 0;

  // Filter timeline and output summary, refreshed after every shot.
  bool filter_started_ = false;
  hal::TimeNs filter_t_ = 0;
  bool have_accepted_shot_ = false;
  hal::TimeNs last_accepted_t_ = 0;
  std::int32_t last_fringe_ = 0;
  double out_bias_ = 0.0;
  double out_scale_ = 0.0;
  double out_bias_var_ = 0.0;
  double out_bias_var_rate_ = 0.0;
  double out_inv_gain_ = 1.0;  // 1 / (1 + s)
  double classical_var_ = 0.0;

  // Classical fault tests: the pending jump (spike or step) and the run of
  // identical readings.
  static constexpr int kStepConfirm = 5;  // samples a new level must persist (spikes are shorter)
  int jump_run_ = 0;
  double jump_level_ = 0.0;
  double last_raw_accel_ = 0.0;
  bool jump_ref_ok_ = false;   // the previous reading is a clean reference
  hal::TimeNs jump_ref_t_ = 0;  // time and counter of the last clean reading
  std::uint32_t jump_ref_seq_ = 0;
  hal::TimeNs jump_span_ns_ = 0;  // kStepConfirm + 2 sample periods: longest gap the jump test spans
  int same_run_ = 0;
  // Fringe re-acquisition: the current run of refused shots.
  struct RefusedShot {
    double a_c_raw = 0.0;  // classical window prediction (uncorrected)
    double var_c = 0.0;
    double signal = 0.0;
    double atoms = 0.0;
    int channel = 0;
  };
  static constexpr int kMaxStreak = 32;
  std::array<RefusedShot, kMaxStreak> streak_{};
  int refusal_streak_ = 0;
  static constexpr int kVindicate = 3;  // fits in a row that clear a suspect prior
  int suspect_fits_ = 0;
  bool reacquiring_ = false;
};

}  // namespace qfusion::core
