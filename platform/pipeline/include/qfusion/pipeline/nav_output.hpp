// The navigation output of qfusiond ([output] navigation_rate_hz): one
// navigation set (protocol/nav_codec.hpp) per `every` engine outputs (one
// engine output per classical sample, counted from the start of the run, as
// FusedDecimator counts), carrying the engine's navigation state and its
// sigma at the block's last sample -- a state is sampled, not averaged. The
// set goes out after that sample's fused frame (if one is due). every 0: off.
// Shared by qfusiond (Pipeline) and qfusion-replay (ReplayDecimation), so a
// replay gives the live frames bit for bit. Allocation-free, deterministic.
#pragma once

#include <cstdint>

#include "qfusion/core/engine.hpp"
#include "qfusion/hal/events.hpp"
#include "qfusion/protocol/nav_codec.hpp"

namespace qfusion::pipeline {

class NavOutput {
 public:
  NavOutput(const protocol::FrameIds& ids, std::uint32_t every) : enc_(ids), every_(every) {}

  // Adds one engine output (engine: the engine that made it, already
  // stepped); true when a set is due, with its frames in out.
  bool push(const hal::FusedOutput& o, const core::Engine& engine, protocol::CanFrame out[protocol::kNavFrames]) {
    if (!tick()) return false;
    make(o, engine, out);
    return true;
  }
  // The same in two steps (the live pipeline's per-sample path only counts):
  // tick() per engine output, true when a set is due; make() then encodes it.
  bool tick() {
    if (every_ == 0 || ++k_ < every_) return false;
    k_ = 0;
    return true;
  }
  void make(const hal::FusedOutput& o, const core::Engine& engine, protocol::CanFrame out[protocol::kNavFrames]) {
    protocol::NavState s;
    s.velocity = o.velocity;
    s.position = o.position;
    s.velocity_sigma = engine.nav_sigma().velocity_sigma();
    s.position_sigma = engine.nav_sigma().position_sigma();
    s.seq = o.seq;
    s.resets = engine.nav_resets();
    enc_.encode(s, out);
    ++sets_;
  }

  std::uint32_t every() const { return every_; }
  std::uint64_t sets() const { return sets_; }
  const protocol::NavSaturations& saturations() const { return enc_.saturations(); }

 private:
  protocol::NavEncoder enc_;
  std::uint32_t every_;
  std::uint32_t k_ = 0;
  std::uint64_t sets_ = 0;
};

}  // namespace qfusion::pipeline
