#include "qfusion/monitor/monitor_state.hpp"

namespace qfusion::monitor {

namespace {

// The output frames are classic CAN, 8 bytes, CRC in byte 7 (can_codec.hpp).
bool classic_frame_ok(const protocol::CanFrame& f) {
  return !protocol::is_fd(f) && f.dlc == 8 && protocol::frame_crc(f.id, f.data) == f.data[7];
}

}  // namespace

MonitorModel::MonitorModel(const protocol::FrameIds& ids, std::int64_t stale_after_ns)
    : ids_(ids), stale_after_ns_(stale_after_ns > 0 ? stale_after_ns : 1), assembler_(ids) {}

void MonitorModel::on_frame(const protocol::CanFrame& f, std::int64_t t_ns) {
  ++state_.counts.frames;
  if ((f.id & (protocol::kCanRtrFlag | protocol::kCanErrFlag)) != 0) {
    ++state_.counts.other_ids;
  } else if (f.id == ids_.fused) {
    on_fused(f, t_ns);
  } else if (f.id == ids_.status) {
    on_status(f, t_ns);
  } else {
    ++state_.counts.other_ids;
  }
}

void MonitorModel::on_fused(const protocol::CanFrame& f, std::int64_t t_ns) {
  hal::FusedOutput o{};
  if (!protocol::decode_fused(f, ids_, o)) {
    ++state_.counts.bad_fused;
    return;
  }
  if (state_.have_fused) {
    // 4-bit rolling counter: d - 1 frames missed (a multiple of 16 lost is unseen).
    const std::uint32_t d = (o.seq - state_.last_fused.seq) & 0x0Fu;
    state_.counts.fused_gaps += (d + 15u) & 0x0Fu;
  }
  o.t = t_ns;
  state_.last_fused = o;
  state_.have_fused = true;
  ++state_.counts.fused;
  state_.trace.push(TracePoint{t_ns, o.accel});
  seen(t_ns);
}

void MonitorModel::on_status(const protocol::CanFrame& f, std::int64_t t_ns) {
  ++state_.counts.status_frames;
  const bool ok = classic_frame_ok(f);
  if (!ok) ++state_.counts.bad_status;
  const int mux = f.data[0] & 0x03;
  protocol::StatusReadback st{};
  const std::uint64_t broken_before = assembler_.broken_sets();
  const bool complete = assembler_.push(f, st);
  const std::uint64_t broken_now = assembler_.broken_sets();
  // One count per broken set, however many of its frames the assembler
  // refuses after the break; partial sets before the first m0 are where the
  // monitor joined the bus, not errors.
  if (ok && mux == 0) seen_m0_ = true;
  bool broken = broken_now != broken_before;
  // An m3 that completed a set in order whose contents decode_status refused.
  if (ok && mux == 3 && !complete && !broken) broken = true;
  if (broken && seen_m0_ && !in_broken_set_) {
    ++state_.counts.broken_sets;
    in_broken_set_ = true;
  }
  // A new m0 after a break: the break was counted against the set before it.
  if (ok && mux == 0) in_broken_set_ = false;
  if (!complete) {
    if (ok) seen(t_ns);
    return;
  }
  ++state_.counts.status_sets;
  const auto d = static_cast<int>(st.decision);
  if (d >= 0 && d < kDecisionCount) ++state_.counts.decisions[d];
  state_.last_status = st;
  state_.have_status = true;
  state_.shots.push(st);
  seen(t_ns);
}

void MonitorModel::seen(std::int64_t t_ns) {
  state_.have_frame = true;
  state_.last_frame_ns = t_ns;
}

std::int64_t MonitorModel::age_ns(std::int64_t now_ns) const {
  if (!state_.have_frame || now_ns < state_.last_frame_ns) return 0;
  return now_ns - state_.last_frame_ns;
}

bool MonitorModel::stale(std::int64_t now_ns) const {
  return !state_.have_frame || age_ns(now_ns) > stale_after_ns_;
}

}  // namespace qfusion::monitor
