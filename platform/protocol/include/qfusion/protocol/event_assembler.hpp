// The one place that turns received CAN frames and GPIO edges into the
// engine's input events, in order. The live daemon (platform/linux), the
// replay tool and the tests all go through it, so a recording replays bit for
// bit. Allocation-free after construction, no I/O.
//
// Two stages:
//   1. Ordering (push_frame / push_edge, then pop): a fixed-size buffer that
//      releases items in (time, rank, arrival) order once their time is at or
//      below the caller's watermark. rank: classical frames 0, GPIO edges 1,
//      every other frame 2 (readouts, unknown ids) -- the same tie rule as the
//      simulator. The live loop pushes everything it drained in one wakeup and
//      pops with watermark = now - hold (hold 0 by default: release all).
//      Something that arrives later with an earlier stamp is released late,
//      i.e. out of time order; the engine copes (per-stream order holds).
//   2. Processing (process_frame / process_edge, called by pop, or directly by
//      a replay that knows the recorded order): CAN times are floored to 1 us
//      (the candump resolution, so the recording holds exactly what the engine
//      saw), rising edges get the next trigger seq (0, 1, 2...), frames are
//      decoded with the latest trigger seq. The result says what to record and
//      what (if anything) to give the engine.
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

// Tie rank at equal times: classical frames 0, edges 1, other frames 2.
int order_rank(const FrameIds& ids, bool is_edge, const CanFrame& f);

struct AssembledItem {
  enum class Kind : std::uint8_t { Frame, Edge };
  Kind kind = Kind::Frame;
  hal::TimeNs t = 0;                          // frames: floored to 1 us
  hal::TimeSource src = hal::TimeSource::Kernel;
  CanFrame frame{};                           // Kind::Frame
  GpioEdge edge{};                            // Kind::Edge (seq and frames_before filled in)
  Reject reject = Reject::None;               // Kind::Frame: decode result
  bool has_event = false;                     // feed `event` to the engine
  hal::InputEvent event{};
};

class EventAssembler {
 public:
  static constexpr std::size_t kCapacity = 512;

  explicit EventAssembler(const FrameIds& ids);

  // Stage 1. False when the buffer is full (the item is not taken: pop first).
  bool push_frame(const CanFrame& f, hal::TimeNs t, hal::TimeSource src);
  bool push_edge(const GpioEdge& e);
  // Releases the next item with time <= watermark, processed (stage 2).
  bool pop(hal::TimeNs watermark, AssembledItem& out);
  bool pop_all(AssembledItem& out);
  std::size_t buffered() const { return count_; }

  // Stage 2, for callers that already have the order.
  AssembledItem process_frame(const CanFrame& f, hal::TimeNs t, hal::TimeSource src);
  AssembledItem process_edge(const GpioEdge& e);

  const Decoder& decoder() const { return decoder_; }
  const DecodeCounters& decode_counters() const { return decoder_.counters(); }
  std::uint64_t frames_processed() const { return frames_processed_; }
  std::uint32_t triggers() const { return next_trigger_seq_; }  // rising edges processed
  std::uint64_t overflows() const { return overflows_; }          // pushes refused (buffer full)

 private:
  struct Slot {
    bool is_edge = false;
    std::uint8_t rank = 0;
    std::uint64_t arrival = 0;
    hal::TimeNs t = 0;
    hal::TimeSource src = hal::TimeSource::Kernel;
    CanFrame frame{};
    GpioEdge edge{};
  };
  bool insert(const Slot& s);
  static bool before(const Slot& a, const Slot& b);

  FrameIds ids_;
  Decoder decoder_;
  std::array<Slot, kCapacity> heap_{};  // binary min-heap on (t, rank, arrival)
  std::size_t count_ = 0;
  std::uint64_t arrival_ = 0;
  std::uint64_t frames_processed_ = 0;
  std::uint32_t next_trigger_seq_ = 0;
  std::uint64_t overflows_ = 0;
};

}  // namespace qfusion::protocol
