#include "qfusion/pipeline/pipeline.hpp"

#include <cstdint>

namespace qfusion::pipeline {

Pipeline::Pipeline(const PipelineConfig& cfg, const hal::Clock& clock, Port& port, Record* record)
    : clock_(clock),
      port_(port),
      record_(record),
      asm_(cfg.ids, cfg.trigger, protocol::classical_period_ns(cfg.engine.classical.rate_hz)),
      out_(cfg.ids),
      dec_(cfg.decimation),
      nav_(cfg.ids, cfg.nav_every),
      engine_(cfg.engine, *this) {
  if (cfg.nav_every > 0) engine_.track_nav_sigma(true);
}

void Pipeline::release(hal::TimeNs watermark) {
  while (asm_.pop(watermark, item_)) handle(item_);
}

void Pipeline::finish() {
  release(INT64_MAX);
  engine_.flush();
}

void Pipeline::handle(const protocol::AssembledItem& item) {
  if (record_ != nullptr) record_->item(item);
  // An accepted navigation reset: applied at the next sample the engine processes.
  if (item.nav_reset) engine_.request_nav_reset();
  if (!item.has_event) return;
  processing_t_ = item.t;
  item.feed(engine_);  // a batch frame: n samples
  processing_t_ = -1;
}

void Pipeline::send(const protocol::CanFrame& f) {
  port_.transmit(f);
  if (record_ != nullptr) record_->output(clock_.now(), f);
}

// Every engine output passes here; one in `decimation` completes a block.
// The send path is kept out of line so the common case saves no registers.
void Pipeline::on_fused(const hal::FusedOutput& out) {
  if (dec_.push(out, decimated_)) send_fused();
  if (nav_.tick()) send_nav(out);
}

void Pipeline::send_fused() {
  send(out_.fused(decimated_));
  fused_sent_++;
  port_.fused_sent(decimated_);
}

void Pipeline::send_nav(const hal::FusedOutput& out) {
  protocol::CanFrame nav[protocol::kNavFrames];
  nav_.make(out, engine_, nav);
  for (const auto& f : nav) send(f);
}

void Pipeline::on_shot(const hal::ShotStatus& st) {
  const std::uint16_t env = port_.environment_health();
  protocol::CanFrame frames[protocol::Encoder::kStatusFrames];
  const int n = out_.status(st, engine_.counters(), asm_, env, frames);
  for (int i = 0; i < n; ++i) send(frames[i]);
  // One health record per set (replay gives the n-th record to the n-th set).
  if (record_ != nullptr) record_->health(clock_.now(), out_.last_health(), asm_.frames_processed());
  status_sets_sent_++;
  port_.shot_sent(st);
}

}  // namespace qfusion::pipeline
