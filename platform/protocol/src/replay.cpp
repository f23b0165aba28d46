#include "qfusion/protocol/replay.hpp"

namespace qfusion::protocol {

Replayer::Replayer(const core::EngineConfig& engine, const FrameIds& ids, const TriggerConfig& trigger)
    : asm_(ids, trigger, classical_period_ns(engine.classical.rate_hz)), out_(ids), engine_(std::make_unique<core::Engine>(engine, *this)) {}

void Replayer::run(const Recording& rec) {
  std::size_t next = 0;
  health_ = [&rec, &next](std::uint16_t& flags) {
    if (next >= rec.health.size()) return false;
    flags = rec.health[next++];
    return true;
  };
  replay_recording(rec, asm_, [this](const AssembledItem& it) { feed(it); });
  finish();
  health_ = nullptr;
}

bool Replayer::run(RecordingStream& rec) {
  health_ = [&rec](std::uint16_t& flags) { return rec.next_health(flags); };
  const bool ok = rec.replay(asm_, [this](const AssembledItem& it) { feed(it); });
  finish();
  health_ = nullptr;
  return ok;
}

void Replayer::feed(const AssembledItem& item) {
  if (item_fn_) item_fn_(item);
  now_ = item.t;
  if (item.nav_reset) engine_->request_nav_reset();  // as Pipeline::handle
  item.feed(*engine_);
}

void Replayer::finish() { engine_->flush(); }

void Replayer::on_fused(const hal::FusedOutput& o) {
  const CanFrame f = out_.fused(o);
  ++fused_;
  if (frame_fn_) frame_fn_(now_, f);
  if (user_ != nullptr) user_->on_fused(o);
}

void Replayer::on_shot(const hal::ShotStatus& st) {
  std::uint16_t env = 0;
  if (health_ && health_(env)) {
    ++health_used_;
  } else {
    env = 0;
    ++health_missing_;
  }
  CanFrame frames[Encoder::kStatusFrames];
  const int n = out_.status(st, engine_->counters(), asm_, env, frames);
  ++sets_;
  if (frame_fn_) {
    for (int i = 0; i < n; ++i) frame_fn_(now_, frames[i]);
  }
  if (user_ != nullptr) user_->on_shot(st);
}

}  // namespace qfusion::protocol
