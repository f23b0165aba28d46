// Fuzz target: the event assembler (event_assembler.hpp), the one place where
// received frames and GPIO edges become engine events: the ordering buffer,
// the trigger rule (glitch, backwards, missing cycles) and the readout
// resync, with hostile times and configurations.
//
// Input: an 8-byte header (the trigger configuration) and then 8-byte
// operations: a valid classical frame (or, with p[5] bit 7, a valid FD batch
// frame of 1..11 samples), a valid readout frame, a raw classic or FD frame, a
// rising, falling or health edge (each after a time step), a pop up to
// now - hold, or a jump of "now" anywhere in the int64 range.
// Checked: never a crash or UB; the buffer holds at most kCapacity items and a
// push is refused only when it is full; every released item is at or below
// the watermark it was popped with; rising edges are accepted, glitches or
// backwards, nothing else; each trigger's seq is the last one + 1 + the
// cycles counted missing in between;
// decoded events are finite; a batch frame's samples have consecutive seqs
// and non-decreasing times; the decoder's and the trigger rule's counters
// add up; and a second assembler fed the same input releases the same items
// (the replay property the daemon relies on).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>

#include "fuzz_check.hpp"
#include "qfusion/protocol/can_codec.hpp"
#include "qfusion/protocol/event_assembler.hpp"

namespace {

using namespace qfusion;
using protocol::AssembledItem;
using protocol::EventAssembler;

constexpr std::int64_t kMs = 1'000'000;

protocol::TriggerConfig config_from(const std::uint8_t* h) {
  protocol::TriggerConfig c{};
  c.cycle_ns = static_cast<std::int64_t>(h[0] % 4) * 500 * kMs;
  c.min_cycle_ns = static_cast<std::int64_t>(h[1] % 4) * 100 * kMs;
  c.missing_factor = 1.1 + 0.1 * static_cast<double>(h[2] % 20);
  c.resync_after = h[3] % 5u;
  c.readout_min_ns = static_cast<std::int64_t>(h[4]) * kMs;
  c.readout_max_ns = h[5] == 0 ? 0 : c.readout_min_ns + static_cast<std::int64_t>(h[5]) * kMs;
  c.first_seq = h[7];
  return c;
}

std::int64_t sat_add(std::int64_t a, std::int64_t b) {
  if (b > 0 && a > std::numeric_limits<std::int64_t>::max() - b) return std::numeric_limits<std::int64_t>::max();
  if (b < 0 && a < std::numeric_limits<std::int64_t>::min() - b) return std::numeric_limits<std::int64_t>::min();
  return a + b;
}

std::int16_t i16(const std::uint8_t* p) {
  return static_cast<std::int16_t>(static_cast<std::uint16_t>(p[0] | (p[1] << 8)));
}

// FNV-1a over what a released item tells the engine and the recorder.
struct Digest {
  std::uint64_t h = 1469598103934665603ull;
  void add(const void* p, std::size_t n) {
    const auto* b = static_cast<const std::uint8_t*>(p);
    for (std::size_t i = 0; i < n; ++i) {
      h ^= b[i];
      h *= 1099511628211ull;
    }
  }
  template <class T>
  void add(const T& v) {
    add(&v, sizeof v);
  }
};

struct Run {
  explicit Run(const protocol::TriggerConfig& c) : as(ids, c), enc(ids), first_seq(c.first_seq) {}

  protocol::FrameIds ids{};
  EventAssembler as;
  protocol::Encoder enc;
  std::uint32_t first_seq = 0;
  Digest digest{};
  hal::TimeNs now = 0;
  std::uint64_t pushed = 0;
  std::uint64_t released = 0;
  std::uint64_t frames_released = 0;
  bool have_trigger = false;
  std::uint32_t last_trigger_seq = 0;
  std::uint64_t missing_at_last_trigger = 0;

  void push_frame(const protocol::CanFrame& f) {
    const std::size_t before = as.buffered();
    const bool ok = as.push_frame(f, now, hal::TimeSource::Kernel);
    check_push(ok, before);
  }
  void push_edge(protocol::EdgeType type) {
    protocol::GpioEdge e{};
    e.t = now;
    e.type = type;
    e.line = 3;
    protocol::set_chip(e, "gpiochip0");
    const std::size_t before = as.buffered();
    const bool ok = as.push_edge(e);
    check_push(ok, before);
  }
  void check_push(bool ok, std::size_t before) {
    if (ok) {
      ++pushed;
      QF_FUZZ_CHECK(as.buffered() == before + 1, "an accepted push did not grow the buffer");
    } else {
      QF_FUZZ_CHECK(before == EventAssembler::kCapacity, "a push refused below capacity");
      QF_FUZZ_CHECK(as.buffered() == before, "a refused push changed the buffer");
    }
    QF_FUZZ_CHECK(as.buffered() <= EventAssembler::kCapacity, "buffer above capacity");
  }

  void pop_until(hal::TimeNs watermark) {
    AssembledItem it{};
    while (as.pop(watermark, it)) check_item(it, watermark);
  }

  void check_item(const AssembledItem& it, hal::TimeNs watermark) {
    ++released;
    QF_FUZZ_CHECK(it.t <= watermark, "an item released above its watermark");
    digest.add(it.kind);
    digest.add(it.t);
    digest.add(it.has_event);
    if (it.kind == AssembledItem::Kind::Frame) {
      ++frames_released;
      digest.add(it.reject);
      QF_FUZZ_CHECK(!it.has_event || it.reject == protocol::Reject::None, "a rejected frame produced an event");
    } else {
      digest.add(it.verdict);
      digest.add(it.edge.seq);
      digest.add(it.edge.frames_before);
      if (it.verdict == protocol::EdgeVerdict::Trigger) {
        QF_FUZZ_CHECK(it.edge.type == protocol::EdgeType::Rising, "a non-rising edge became a trigger");
        QF_FUZZ_CHECK(it.has_event && it.event.kind == hal::InputEvent::Kind::Trigger,
                      "an accepted trigger without its event");
        const std::uint32_t seq = it.event.trigger.seq;
        // Each trigger's seq is the previous one + 1 + the cycles counted
        // missing in between (mod 2^32: 2^32 cycles of a hostile log wrap
        // it); the first one is first_seq.
        const std::uint64_t missing = as.trigger_counters().missing;
        const auto expected = have_trigger
                                  ? static_cast<std::uint32_t>(last_trigger_seq + 1u +
                                                               static_cast<std::uint32_t>(missing - missing_at_last_trigger))
                                  : first_seq;
        QF_FUZZ_CHECK(seq == expected, "trigger seq is not the last + 1 + the cycles counted missing");
        have_trigger = true;
        last_trigger_seq = seq;
        missing_at_last_trigger = missing;
      } else {
        QF_FUZZ_CHECK(!it.has_event, "an edge that is not a trigger produced an event");
      }
    }
    QF_FUZZ_CHECK(it.has_event == (it.events() > 0), "has_event disagrees with the event count");
    QF_FUZZ_CHECK(it.event_count <= protocol::kMaxFrameEvents, "more events than a frame can carry");
    const bool batch = it.kind == AssembledItem::Kind::Frame && it.frame.id == ids.classical_batch;
    QF_FUZZ_CHECK(it.events() <= 1 || batch, "several events from a frame that is no batch frame");
    digest.add(it.event_count);
    for (std::size_t i = 0; i < it.events(); ++i) {
      const hal::InputEvent& ev = it.event_at(i);
      check_event(ev);
      if (i > 0) {
        const hal::ClassicalSample& prev = it.event_at(i - 1).classical;
        QF_FUZZ_CHECK(ev.kind == hal::InputEvent::Kind::Classical && ev.classical.seq == prev.seq + 1u,
                      "batch samples without consecutive seqs");
        QF_FUZZ_CHECK(ev.classical.t >= prev.t && ev.classical.t <= it.t, "batch sample times out of order");
      }
    }
  }

  void check_event(const hal::InputEvent& ev) {
    digest.add(ev.kind);
    switch (ev.kind) {
      case hal::InputEvent::Kind::Classical:
        QF_FUZZ_CHECK(std::isfinite(ev.classical.accel), "non-finite classical sample");
        digest.add(ev.classical.seq);
        digest.add(ev.classical.accel);
        digest.add(ev.classical.t);
        break;
      case hal::InputEvent::Kind::Readout:
        QF_FUZZ_CHECK(std::isfinite(ev.readout.signal) && std::isfinite(ev.readout.atoms), "non-finite readout");
        QF_FUZZ_CHECK(ev.readout.channel < 2, "readout channel out of range");
        digest.add(ev.readout.seq);
        digest.add(ev.readout.channel);
        digest.add(ev.readout.signal);
        break;
      case hal::InputEvent::Kind::Trigger:
        digest.add(ev.trigger.seq);
        break;
      default:
        break;
    }
  }

  void finish() {
    AssembledItem it{};
    while (as.pop_all(it)) check_item(it, std::numeric_limits<hal::TimeNs>::max());
    QF_FUZZ_CHECK(as.buffered() == 0, "pop_all left items behind");
    QF_FUZZ_CHECK(released == pushed, "items pushed and released differ");
    const auto& d = as.decode_counters();
    QF_FUZZ_CHECK(d.frames == frames_released && as.frames_processed() == frames_released,
                  "decoder frame count differs from the frames released");
    QF_FUZZ_CHECK(d.accepted + d.rejected_total() == d.frames, "decode counters do not add up");
    const auto& tc = as.trigger_counters();
    QF_FUZZ_CHECK(tc.accepted + tc.glitches + tc.backwards == tc.edges, "trigger counters do not add up");
    QF_FUZZ_CHECK(tc.readouts_withheld <= tc.readout_mismatches, "more readouts withheld than mismatched");
    QF_FUZZ_CHECK(tc.resyncs <= tc.readout_mismatches, "a resync without a mismatch");
  }
};

void run(const std::uint8_t* data, std::size_t size, Run& r) {
  const hal::TimeNs hold = static_cast<hal::TimeNs>(data[6]) * kMs;
  std::uint32_t classical_seq = 0;
  for (std::size_t off = 8; off + 8 <= size; off += 8) {
    const std::uint8_t* p = data + off;
    switch (p[0] % 8) {
      case 0: {  // classical frame, valid encoding; p[5] bit 7: an FD batch frame
        r.now = sat_add(r.now, static_cast<std::int64_t>(p[1]) * kMs / 10);
        classical_seq += p[4] % 3u;  // repeats and gaps too
        hal::ClassicalSample s[protocol::kMaxBatchSamples]{};
        const int n = (p[5] & 0x80u) != 0 ? 1 + (p[5] & 0x7Fu) % protocol::kMaxBatchSamples : 0;
        for (int i = 0; i < (n > 0 ? n : 1); ++i) {
          s[i].t = r.now;
          s[i].seq = classical_seq + static_cast<std::uint32_t>(i);
          s[i].accel = 1e-3 * static_cast<double>(i16(p + 2)) + 0.25 * i;
        }
        if (n == 0) {
          r.push_frame(r.enc.classical(s[0]));
        } else {
          protocol::CanFrame f{};
          QF_FUZZ_CHECK(r.enc.classical_batch(s, n, 10u * p[6], f), "a valid batch did not encode");
          classical_seq += static_cast<std::uint32_t>(n - 1);
          r.push_frame(f);
        }
        break;
      }
      case 1: {  // readout frame, valid encoding
        r.now = sat_add(r.now, static_cast<std::int64_t>(p[1]) * kMs);
        hal::ShotReadout ro{};
        ro.t_rx = r.now;
        ro.channel = static_cast<std::uint8_t>(p[2] & 1u);
        ro.seq = p[3];
        ro.signal = static_cast<double>(i16(p + 4)) / 32767.0;
        ro.atoms = 100.0 * static_cast<double>(p[6]);
        r.push_frame(r.enc.readout(ro));
        break;
      }
      case 2: {  // raw frame: known or random id, any DLC and bytes; p[4] bit 4: FD
        protocol::CanFrame f{};
        const std::uint32_t pick = p[1] % 7u;
        const std::uint32_t known[6] = {r.ids.classical, r.ids.readout[0], r.ids.readout[1], r.ids.fused,
                                        r.ids.status,    r.ids.classical_batch};
        f.id = pick < 6 ? known[pick] : (static_cast<std::uint32_t>(p[2]) << 24 | p[3]);
        const bool fd = (p[4] & 0x10u) != 0;
        // FD: any length code 0..15 as its FD length, or (code 15 + bit 5) a length beyond 64.
        static constexpr std::uint8_t kFdLen[16] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64};
        f.dlc = fd ? ((p[4] & 0x2Fu) == 0x2Fu ? 200 : kFdLen[p[4] % 16u]) : static_cast<std::uint8_t>(p[4] % 16u);
        f.flags = fd ? static_cast<std::uint8_t>(protocol::kCanFdFdf | (p[4] >> 6)) : 0;
        const int nbytes = fd ? protocol::kCanFdMaxLen : 8;
        for (int i = 0; i < nbytes; ++i) f.data[i] = p[1 + (i % 7)] ^ static_cast<std::uint8_t>(i * 37);
        if (fd && f.dlc > 0 && f.dlc <= protocol::kCanFdMaxLen && (p[5] & 1u) != 0) {
          f.data[f.dlc - 1] = protocol::frame_crc(f.id, f.data, f.dlc - 1u);  // past the CRC check
        }
        r.push_frame(f);
        break;
      }
      case 3: {  // rising edge after up to 65.5 s, in ms
        r.now = sat_add(r.now, static_cast<std::int64_t>(p[1] | (p[2] << 8)) * kMs);
        r.push_edge(protocol::EdgeType::Rising);
        break;
      }
      case 4:  // falling edge
        r.now = sat_add(r.now, static_cast<std::int64_t>(p[1]) * kMs);
        r.push_edge(protocol::EdgeType::Falling);
        break;
      case 5:  // the live loop's pop
        r.pop_until(sat_add(r.now, -hold));
        break;
      case 6: {  // "now" jumps anywhere in int64 (56 bits, scaled by 256): backwards, far ahead
        std::uint64_t v = 0;
        for (int i = 1; i < 8; ++i) v |= static_cast<std::uint64_t>(p[i]) << (8 * (i - 1));
        r.now = static_cast<std::int64_t>(v << 8);
        break;
      }
      default:  // health record
        r.now = sat_add(r.now, static_cast<std::int64_t>(p[1]) * kMs);
        r.push_edge(protocol::EdgeType::Health);
        break;
    }
  }
  r.finish();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 8) return 0;
  const protocol::TriggerConfig c = config_from(data);
  Run a(c);
  run(data, size, a);
  Run b(c);
  run(data, size, b);
  QF_FUZZ_CHECK(a.digest.h == b.digest.h && a.released == b.released,
                "the same input released different items (not replayable)");
  return 0;
}
