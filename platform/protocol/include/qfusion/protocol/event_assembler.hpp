// The one place that turns received CAN frames and GPIO edges into the
// engine's input events, in order. The live daemon (platform/linux), the
// replay tool and the tests all go through it, so a recording replays bit for
// bit. Allocation-free after construction, no I/O.
//
// Two stages:
//   1. Ordering (push_frame / push_edge, then pop): a fixed-size buffer that
//      releases items in (time, rank, arrival) order once their time is at or
//      below the caller's watermark. rank: classical frames 0 (batch frames
//      too, at their receive time), GPIO edges 1,
//      every other frame 2 (readouts, unknown ids) -- the same tie rule as the
//      simulator. The live loop pushes everything it drained in one wakeup and
//      pops with watermark = now - hold (hold 0 by default: release all).
//      Something that arrives later with an earlier stamp is released late,
//      i.e. out of time order; the engine copes (per-stream order holds).
//   2. Processing (process_frame / process_edge, called by pop, or directly by
//      a replay that knows the recorded order): CAN times are floored to 1 us
//      (the candump resolution, so the recording holds exactly what the engine
//      saw); frames are decoded with the latest trigger seq (a batch frame
//      into its n classical samples, in order); rising edges go
//      through the trigger rule below. The result says what to record and what
//      (if anything) to give the engine.
//
// Trigger rule (owned here so live and replay agree; from the Linux side's
// TriggerTracker): every rising edge is one interferometer cycle, except
//   glitch     closer than min_cycle_ns to the previous accepted edge (double
//              trigger, ringing): counted, no seq, no event;
//   backwards  not after the previous accepted edge: counted, no event;
//   missing    a gap above missing_factor * cycle_ns: round(gap / cycle) - 1
//              cycles were missed; counted, and the seq jumps by as many so the
//              next trigger keeps the sensor's cycle numbering (its readout
//              carries that number mod 2^8).
// The first accepted edge gets seq first_seq (0). cycle_ns 0 disables the
// missing rule, min_cycle_ns 0 the glitch rule. The seq a caller puts in
// GpioEdge::seq is ignored (the edge log's seq column is what this computed).
// Falling edges are recorded and ignored.
//
// Readout resync: the edge timing can misnumber a cycle (an edge late by more
// than (missing_factor - 1) cycles looks like a missed cycle; an extra edge
// beyond min_cycle_ns, or an early one followed by a long gap, shifts the
// count; a daemon started while the sensor runs begins at 0, the sensor
// elsewhere), and the trigger seq would stay off from the sensor's counter for
// the rest of the session. So each decoded readout is also matched by time.
// Its partner is the accepted trigger with readout_min_ns <= t_rx - t_trigger
// <= readout_max_ns (2T .. engine.timing.max_readout_latency_s: the engine's
// own pairing window): the only one in that window, or, once a readout has
// agreed with its partner, the one whose delay is nearest to that agreed
// delay (the sensor's latency is fixed). No partner: nothing is learned.
// A readout whose seq differs from its partner's is a mismatch. When the
// readouts of resync_after distinct partners in a row mismatch by the same
// offset (sensor counter - trigger seq), that offset is adopted (a resync):
// from then on a readout carries seq = its counter - offset, the seq of the
// trigger it belongs to, and pairs again. Trigger seqs stay as numbered
// (monotonic). Mismatching readouts before the resync are withheld from the
// engine: their counter and their time name different triggers, so they could
// only stay unpaired or pair wrongly. A readout that agrees with its partner
// ends a mismatch run. readout_max_ns 0 or resync_after 0: no resync (and
// readouts pass as decoded). Cost of a misnumbered edge: the shot of the
// edge itself and resync_after - 1 more (docs/faults.md).
//
// Recording = every processed item, in processing order: frames to the
// candump log (their floored monotonic time as the stamp), edges to the edge
// log with frames_before = frames processed before them.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "qfusion/hal/events.hpp"
#include "qfusion/hal/interfaces.hpp"
#include "qfusion/protocol/can_codec.hpp"
#include "qfusion/protocol/gpio_log.hpp"

namespace qfusion::protocol {

inline constexpr hal::TimeNs kCanTimeQuantumNs = 1000;  // candump: microseconds

// Floors t to the candump resolution.
hal::TimeNs quantise_can_time(hal::TimeNs t);

// Tie rank at equal times: classical (and batch) frames 0, edges 1, other frames 2.
int order_rank(const FrameIds& ids, bool is_edge, const CanFrame& f);

struct TriggerConfig {
  std::int64_t cycle_ns = 0;        // nominal interferometer cycle; 0: no missing-trigger rule
  std::int64_t min_cycle_ns = 0;    // closer edges are glitches; 0: no glitch rule
  double missing_factor = 1.5;      // gap > factor * cycle: cycles missed
  std::uint32_t first_seq = 0;      // seq of the first accepted edge
  std::int64_t readout_min_ns = 0;  // readout resync window after its trigger: from (2T)
  std::int64_t readout_max_ns = 0;  // .. to (max readout latency); 0: no resync
  std::uint32_t resync_after = 2;   // mismatching partners in a row that adopt a new offset; 0: off
};

struct TriggerCounters {
  std::uint64_t edges = 0;          // rising edges processed
  std::uint64_t accepted = 0;       // became triggers
  std::uint64_t glitches = 0;
  std::uint64_t backwards = 0;
  std::uint64_t missing = 0;        // cycles without an edge (seq advanced over them)
  std::uint64_t gap_events = 0;     // gaps with at least one missing cycle
  std::uint64_t falling = 0;        // falling edges (ignored)
  std::uint64_t readout_mismatches = 0;  // readouts whose seq differs from their trigger in time
  std::uint64_t readouts_withheld = 0;   // of those, not given to the engine (before a resync)
  std::uint64_t resyncs = 0;        // new readout offsets adopted
};

enum class EdgeVerdict : std::uint8_t { Trigger, Glitch, Backwards, Ignored };

struct AssembledItem {
  enum class Kind : std::uint8_t { Frame, Edge };
  Kind kind = Kind::Frame;
  hal::TimeNs t = 0;                          // frames: floored to 1 us
  hal::TimeSource src = hal::TimeSource::Kernel;
  CanFrame frame{};                           // Kind::Frame
  GpioEdge edge{};                            // Kind::Edge (seq and frames_before filled in)
  EdgeVerdict verdict = EdgeVerdict::Ignored; // Kind::Edge
  Reject reject = Reject::None;               // Kind::Frame: decode result
  bool has_event = false;                     // feed event_at(0 .. event_count - 1) to the engine
  bool nav_reset = false;                     // Kind::Frame: an accepted navigation reset (no event)
  hal::InputEvent event{};                    // the first (usually only) event
  std::uint8_t event_count = 0;               // 0, 1, or the n samples of a batch frame
  hal::InputEvent more[kMaxFrameEvents - 1]{};  // events 1 .. event_count - 1 (batch frames)

  const hal::InputEvent& event_at(std::size_t i) const { return i == 0 ? event : more[i - 1]; }
  // The events to feed: none without has_event, else event_count (at least 1,
  // so an item filled in by hand with has_event and event alone works).
  std::size_t events() const {
    if (!has_event) return 0;
    return event_count > 0 ? (event_count < kMaxFrameEvents ? event_count : kMaxFrameEvents) : 1;
  }
  // Feeds the events to an engine in order: the first, then the rest of a
  // batch frame in one call (core::Engine::on_events).
  template <class EngineT>
  void feed(EngineT& engine) const {
    const std::size_t n = events();
    if (n == 0) return;
    engine.on_event(event);
    if (n > 1) engine.on_events(more, n - 1);
  }
  // Calls fn(const hal::InputEvent&) for every event, in order.
  template <class Fn>
  void for_each_event(Fn&& fn) const {
    const std::size_t n = events();
    for (std::size_t i = 0; i < n; ++i) fn(event_at(i));
  }
};

class EventAssembler {
 public:
  static constexpr std::size_t kCapacity = 512;

  // classical_period_ns stamps the samples of batch frames (Decoder).
  explicit EventAssembler(const FrameIds& ids, const TriggerConfig& trigger = {},
                          std::int64_t classical_period_ns = kDefaultClassicalPeriodNs);

  // Stage 1. False when the buffer is full (the item is not taken: pop first).
  // crc_checked: the caller verified the frame's CRC with frame_crc (the
  // live loop's batch stamp filter does), so the decoder skips it.
  bool push_frame(const CanFrame& f, hal::TimeNs t, hal::TimeSource src, bool crc_checked = false);
  bool push_edge(const GpioEdge& e);
  // Releases the next item with time <= watermark, processed (stage 2).
  bool pop(hal::TimeNs watermark, AssembledItem& out);
  bool pop_all(AssembledItem& out);
  std::size_t buffered() const { return count_; }

  // Stage 2, for callers that already have the order.
  AssembledItem process_frame(const CanFrame& f, hal::TimeNs t, hal::TimeSource src);
  // The same into an existing item (no per-frame zeroing; more[] past
  // event_count keeps what it held).
  void process_frame(const CanFrame& f, hal::TimeNs t, hal::TimeSource src, AssembledItem& out,
                     bool crc_checked = false);
  AssembledItem process_edge(const GpioEdge& e);

  const Decoder& decoder() const { return decoder_; }
  const DecodeCounters& decode_counters() const { return decoder_.counters(); }
  std::uint64_t frames_processed() const { return frames_processed_; }
  const TriggerCounters& trigger_counters() const { return trig_c_; }
  const TriggerConfig& trigger_config() const { return trig_; }
  bool have_trigger() const { return have_trigger_; }
  std::uint32_t last_trigger_seq() const { return last_seq_; }
  std::uint64_t overflows() const { return overflows_; }          // pushes refused (buffer full)
  // Sensor counter minus trigger seq, as adopted by the last resync (0 before any).
  std::int32_t readout_offset() const { return static_cast<std::int32_t>(offset_); }

 private:
  struct Slot {
    bool is_edge = false;
    std::uint8_t rank = 0;
    std::uint64_t arrival = 0;
    hal::TimeNs t = 0;
    hal::TimeSource src = hal::TimeSource::Kernel;
    bool crc_checked = false;
    CanFrame frame{};
    GpioEdge edge{};
  };
  bool insert(const Slot& s);
  static bool before(const Slot& a, const Slot& b);
  bool resync_readout(hal::ShotReadout& r);  // false: withheld
  bool time_partner(hal::TimeNs t_rx, std::uint32_t& seq, hal::TimeNs& lag) const;

  // The last accepted triggers, for the readout resync's time match.
  struct RecentTrigger {
    hal::TimeNs t = 0;
    std::uint32_t seq = 0;
  };
  static constexpr std::size_t kRecentTriggers = 8;

  FrameIds ids_;
  Decoder decoder_;
  hal::InputEvent ev_[kMaxFrameEvents]{};  // decode scratch, reused per frame
  std::array<Slot, kCapacity> heap_{};  // binary min-heap on (t, rank, arrival)
  std::size_t count_ = 0;
  std::uint64_t arrival_ = 0;
  std::uint64_t frames_processed_ = 0;
  std::uint64_t overflows_ = 0;
  TriggerConfig trig_;
  TriggerCounters trig_c_{};
  bool have_trigger_ = false;
  hal::TimeNs last_trigger_t_ = 0;
  std::uint32_t last_seq_ = 0;
  std::uint32_t next_seq_ = 0;
  std::array<RecentTrigger, kRecentTriggers> recent_{};
  std::size_t recent_count_ = 0;
  std::size_t recent_next_ = 0;
  std::uint32_t offset_ = 0;          // sensor counter - trigger seq (mod 2^32)
  std::uint32_t cand_offset_ = 0;     // the offset the current mismatch run points to
  std::uint32_t cand_partner_ = 0;    // the last partner in that run
  std::uint32_t mismatch_run_ = 0;    // distinct partners in the run
  bool have_lag_ = false;             // a readout has agreed with its partner
  hal::TimeNs lag_ns_ = 0;            // and came this long after it
};

}  // namespace qfusion::protocol
