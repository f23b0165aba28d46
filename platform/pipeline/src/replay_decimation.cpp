#include "qfusion/pipeline/replay_decimation.hpp"

#include <utility>

namespace qfusion::pipeline {

ReplayDecimation::ReplayDecimation(protocol::Replayer& rp, const protocol::FrameIds& ids, std::uint32_t decimation,
                                   protocol::Replayer::FrameFn fn, hal::OutputSink* user, std::uint32_t nav_every)
    : enc_(ids),
      dec_(decimation),
      nav_(ids, nav_every),
      engine_(rp.engine()),
      fn_(std::move(fn)),
      user_(user),
      fused_id_(ids.fused) {
  rp.set_frame_sink([this](hal::TimeNs t, const protocol::CanFrame& f) {
    // The Replayer emits a fused frame, then calls on_fused with its output.
    if (f.id == fused_id_) t_ = t;  // the time of the output being handled (navigation sets too)
    if (dec_.factor() > 1 && f.id == fused_id_) return;
    if (f.id == fused_id_) ++fused_;
    if (fn_) fn_(t, f);
  });
  rp.set_output_sink(this);
  if (nav_every > 0) rp.engine().track_nav_sigma(true);
}

void ReplayDecimation::on_fused(const hal::FusedOutput& o) {
  if (user_ != nullptr) user_->on_fused(o);
  hal::FusedOutput d;
  // Decimation 1: the Replayer's own frame went through.
  if (dec_.factor() > 1 && dec_.push(o, d)) {
    ++fused_;
    if (fn_) fn_(t_, enc_.fused(d));
  }
  protocol::CanFrame nav[protocol::kNavFrames];
  if (nav_.push(o, engine_, nav) && fn_) {
    for (const auto& f : nav) fn_(t_, f);
  }
}

void ReplayDecimation::on_shot(const hal::ShotStatus& st) {
  if (user_ != nullptr) user_->on_shot(st);
}

}  // namespace qfusion::pipeline
