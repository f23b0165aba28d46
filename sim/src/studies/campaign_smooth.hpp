// A Monte Carlo run smoothed afterwards (CampaignOptions::smooth): the
// run's filter steps and fused outputs recorded (smoother/session_recorder),
// the whole run smoothed (smoother/rts_smoother), and the smoothed errors
// and sigmas taken at the bin ends as RunBins takes the real-time ones.
#pragma once

#include <cstdint>
#include <vector>

#include "qfusion/core/config.hpp"
#include "qfusion/sim/montecarlo.hpp"
#include "qfusion/sim/run.hpp"
#include "qfusion/smoother/session_recorder.hpp"

namespace qfusion::sim {

// Forwards everything to the campaign's own observer and records the samples
// (with the true velocity, position and bias) for the smoother.
class SmoothFeed final : public RunObserver {
 public:
  explicit SmoothFeed(RunObserver& inner);
  bool open();  // false: no temporary file
  void on_sample(const SampleRecord& r) override;
  void on_shot(const ShotRecord& r) override { inner_.on_shot(r); }
  void on_progress(double f) override { inner_.on_progress(f); }
  smoother::SessionRecorder& recorder() { return rec_; }

 private:
  RunObserver& inner_;
  smoother::SessionRecorder rec_;
};

// Smooths the recorded run and fills out (nbins * kSmoothFields) at the
// first sample at or after each bin end; false when the run cannot be
// smoothed (no accepted shot), out then stays zero.
bool smooth_run_bins(const SmoothFeed& feed, const core::EngineConfig& cfg, hal::TimeNs t_start, hal::TimeNs bin_ns,
                     std::size_t nbins, std::vector<double>& out);

}  // namespace qfusion::sim
