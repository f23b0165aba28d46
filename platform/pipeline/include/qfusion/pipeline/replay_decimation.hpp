// The fused-output decimation of qfusiond ([output] decimation, Pipeline)
// for an offline protocol::Replayer, so qfusion-replay gives the live frames
// bit for bit: the Replayer's own per-sample fused frames are withheld and
// one frame per block of FusedDecimator is encoded in their place (its own
// rolling counter, +1 per sent frame, as the daemon's). Status frames and
// every other frame pass through in order. Decimation 1 passes every frame
// through untouched.
//
//   protocol::Replayer rp(...);
//   pipeline::ReplayDecimation dec(rp, ids, cfg.output.decimation, frame_fn, csv_or_null);
//   rp.run(rec);
#pragma once

#include <cstdint>

#include "qfusion/hal/interfaces.hpp"
#include "qfusion/pipeline/fused_decimator.hpp"
#include "qfusion/pipeline/nav_output.hpp"
#include "qfusion/protocol/can_codec.hpp"
#include "qfusion/protocol/replay.hpp"

namespace qfusion::pipeline {

class ReplayDecimation final : public hal::OutputSink {
 public:
  // Installs itself as rp's frame and output sink; frames go to fn, the
  // engine's outputs (every one, before decimation) to user when not null.
  ReplayDecimation(protocol::Replayer& rp, const protocol::FrameIds& ids, std::uint32_t decimation,
                   protocol::Replayer::FrameFn fn, hal::OutputSink* user, std::uint32_t nav_every = 0);
  ReplayDecimation(const ReplayDecimation&) = delete;  // rp holds a pointer to this
  ReplayDecimation& operator=(const ReplayDecimation&) = delete;

  std::uint64_t fused_frames() const { return fused_; }  // fused frames sent (after decimation)
  const NavOutput& nav_output() const { return nav_; }

  void on_fused(const hal::FusedOutput& o) override;
  void on_shot(const hal::ShotStatus& st) override;

 private:
  protocol::Encoder enc_;
  FusedDecimator dec_;
  NavOutput nav_;
  const core::Engine& engine_;
  protocol::Replayer::FrameFn fn_;
  hal::OutputSink* user_;
  std::uint32_t fused_id_;
  hal::TimeNs t_ = 0;  // time of the withheld frame of the output being handled
  std::uint64_t fused_ = 0;
};

}  // namespace qfusion::pipeline
