#include "qfusion/linux/batch_stamps.hpp"

namespace qfusion::linux_backend {

namespace {
constexpr std::int64_t kReanchorNs = 1'000'000'000;
constexpr std::int64_t kLeakPpm = 200;
}  // namespace

std::int64_t BatchStampFilter::stamp(const protocol::CanFrame& f, std::int64_t t) {
  bool crc_ok = false;
  return stamp(f, t, crc_ok);
}

std::int64_t BatchStampFilter::stamp(const protocol::CanFrame& f, std::int64_t t, bool& crc_ok) {
  crc_ok = false;
  if (f.id != id_ || !protocol::is_fd(f) || f.dlc < 8) return t;
  const int n = f.data[2] & 0x0F;
  if (n < 1 || n > protocol::kMaxBatchSamples || f.dlc != protocol::batch_frame_length(n)) return t;
  if (protocol::frame_crc(f.id, f.data, static_cast<std::size_t>(f.dlc - 1)) != f.data[f.dlc - 1]) return t;
  crc_ok = true;
  const auto counter0 = static_cast<std::uint16_t>(f.data[0] | (f.data[1] << 8));
  const std::int64_t age = static_cast<std::int64_t>(f.data[4] | (f.data[5] << 8)) * 1000;
  const auto last = static_cast<std::uint16_t>(counter0 + n - 1);
  frames_++;
  const auto d = static_cast<std::uint16_t>(last - last_counter_);
  bool anchor = !have_ || d >= 0x8000u;
  const std::int64_t seq = anchor ? 0 : seq_ + d;
  const std::int64_t o = (t - age) - seq * period_;
  if (!anchor) {
    const std::int64_t leaked = o_min_ + (static_cast<std::int64_t>(d) * period_ * kLeakPpm) / 1'000'000;
    if (o - leaked > kReanchorNs || leaked - o > kReanchorNs) {
      anchor = true;
    } else {
      o_min_ = o < leaked ? o : leaked;
    }
  }
  if (anchor) {
    anchors_++;
    seq_ = 0;
    o_min_ = (t - age);
  } else {
    seq_ = seq;
  }
  last_counter_ = last;
  std::int64_t inst = o_min_ + seq_ * period_;  // the last sample's instant
  std::int64_t out = inst + age;
  if (have_ && !anchor) {
    // Two guards on what the decoder and the assembler get: the frame's
    // first sample at least half a period after the previous frame's last
    // (the instants stay increasing while o_min falls to a new minimum),
    // and the frame's own stamp after the previous one's (the assembler
    // orders by it: a frame whose age fell would otherwise overtake its
    // predecessor).
    const std::int64_t missed = static_cast<std::int64_t>(d) > n ? static_cast<std::int64_t>(d) - n : 0;
    const std::int64_t min_inst = last_inst_ + (n - 1 + missed) * period_ + period_ / 2;
    if (inst < min_inst) inst = min_inst;
    out = inst + age;
    if (out < last_out_ + 1000) out = last_out_ + 1000;
  }
  have_ = true;
  last_inst_ = out - age;
  last_out_ = out;
  if (out < t) {
    adjusted_++;
    if (t - out > max_shift_) max_shift_ = t - out;
  }
  return out;
}

}  // namespace qfusion::linux_backend
