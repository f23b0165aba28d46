// The codec, the assembler and the output stage do not allocate: the live
// loop calls them for every frame. Counted with the replacing allocator of
// tests/support (this binary only).
#include <catch2/catch.hpp>

#include "counting_allocator.hpp"
#include "qfusion/protocol/candump.hpp"
#include "qfusion/protocol/event_assembler.hpp"
#include "qfusion/protocol/gpio_log.hpp"
#include "qfusion/protocol/output_stage.hpp"

using namespace qfusion::protocol;
namespace hal = qfusion::hal;
namespace core = qfusion::core;
using qfusion::testsupport::alloc_counts;
using qfusion::testsupport::reset_alloc_counts;

TEST_CASE("codec, assembler, output stage and line formatters do not allocate") {
  const FrameIds ids{};
  Encoder enc(ids);
  EventAssembler a(ids, TriggerConfig{1'000'000'000, 200'000'000, 1.5, 0});
  OutputStage out(ids);
  core::EngineCounters counters;
  char line[128];
  reset_alloc_counts();
  std::uint64_t accepted = 0;
  for (std::uint32_t k = 0; k < 20000; ++k) {
    hal::ClassicalSample s;
    s.t = static_cast<hal::TimeNs>(k) * 5'000'000;
    s.seq = k;
    s.accel = 0.001 * k;
    CanFrame f = enc.classical(s);
    if (k % 100 == 7) f.data[1] ^= 1;  // some rejects too
    a.push_frame(f, s.t, hal::TimeSource::Kernel);
    if (k % 200 == 0) {
      GpioEdge e{};
      e.t = s.t + 1'300'000;
      a.push_edge(e);
      hal::ShotReadout r;
      r.seq = k / 200;
      r.signal = 0.5;
      r.atoms = 1e4;
      a.push_frame(enc.readout(r), s.t + 23'000'000, hal::TimeSource::Kernel);
    }
    AssembledItem it;
    while (a.pop(s.t, it)) {
      accepted += it.has_event ? 1 : 0;
      if (it.kind == AssembledItem::Kind::Frame) {
        format_candump_line(line, sizeof line, it.t, "vcan0", it.frame);
      } else {
        format_edge_line(line, sizeof line, it.edge);
      }
    }
    hal::FusedOutput o;
    o.accel = s.accel;
    CanFrame fused = out.fused(o);
    hal::FusedOutput back;
    decode_fused(fused, ids, back);
    if (k % 200 == 0) {
      CanFrame st[Encoder::kStatusFrames];
      out.status(hal::ShotStatus{}, counters, a, 0, st);
      StatusReadback rb;
      decode_status(st, ids, rb);
    }
  }
  const auto c = alloc_counts();
  CHECK(accepted > 19000);
  CHECK(c.total() == 0);
}

TEST_CASE("CAN FD batch frames: encoder, decoder, assembler and the candump line do not allocate") {
  const FrameIds ids{};
  Encoder enc(ids);
  EventAssembler a(ids, TriggerConfig{}, 250'000);
  char line[kCandumpLineMax];
  reset_alloc_counts();
  std::uint64_t samples = 0;
  for (std::uint32_t k = 0; k < 5000; ++k) {
    hal::ClassicalSample s[kMaxBatchSamples];
    for (int i = 0; i < 8; ++i) {
      s[i].seq = 8 * k + static_cast<std::uint32_t>(i);
      s[i].accel = 1e-3 * s[i].seq;
    }
    CanFrame f;
    enc.classical_batch(s, 8, 20, f);
    if (k % 100 == 7) f.data[9] ^= 1;  // some rejects too
    const hal::TimeNs t = static_cast<hal::TimeNs>(k) * 2'000'000;
    a.push_frame(f, t, hal::TimeSource::Kernel);
    AssembledItem it;
    while (a.pop(t, it)) {
      it.for_each_event([&](const hal::InputEvent&) { ++samples; });
      format_candump_line(line, sizeof line, it.t, "vcan0", it.frame);
    }
  }
  const auto c = alloc_counts();
  CHECK(samples == 8u * (5000u - 50u));
  CHECK(c.total() == 0);
}
