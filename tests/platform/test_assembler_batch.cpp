// Classical batch frames (CAN FD) through the EventAssembler and the WireFeed:
// a batch frame yields its n samples in order with the receiver's stamps, the
// tie rank of classical frames, rejected batches give no event; the feed packs
// consecutive samples, keeps the wire in time order, splits at counter breaks
// and sends the rest at the end.
#include <catch2/catch.hpp>

#include <cstdint>
#include <vector>

#include "qfusion/protocol/event_assembler.hpp"
#include "qfusion/protocol/wire_feed.hpp"

using namespace qfusion::protocol;
namespace hal = qfusion::hal;

namespace {

const FrameIds kIds{};
constexpr std::int64_t kPeriod = 250'000;  // 4 kHz

CanFrame batch_frame(Encoder& enc, std::uint32_t seq0, int n, std::uint32_t age_us) {
  hal::ClassicalSample s[kMaxBatchSamples];
  for (int i = 0; i < n; ++i) {
    s[i].seq = seq0 + static_cast<std::uint32_t>(i);
    s[i].accel = 0.001 * (seq0 + static_cast<std::uint32_t>(i));
  }
  CanFrame f;
  REQUIRE(enc.classical_batch(s, n, age_us, f));
  return f;
}

// A scripted event source.
class Script final : public hal::EventSource {
 public:
  std::vector<hal::InputEvent> ev;
  std::size_t next_i = 0;
  bool next(hal::InputEvent& out) override {
    if (next_i >= ev.size()) return false;
    out = ev[next_i++];
    return true;
  }
  void sample(hal::TimeNs t, std::uint32_t seq) {
    hal::InputEvent e;
    e.kind = hal::InputEvent::Kind::Classical;
    e.classical.t = t;
    e.classical.seq = seq;
    e.classical.accel = 0.5;
    ev.push_back(e);
  }
  void readout(hal::TimeNs t, std::uint32_t seq) {
    hal::InputEvent e;
    e.kind = hal::InputEvent::Kind::Readout;
    e.readout.t_rx = t;
    e.readout.seq = seq;
    e.readout.signal = 0.1;
    e.readout.atoms = 1000;
    ev.push_back(e);
  }
};

}  // namespace

TEST_CASE("a batch frame yields its samples in order with the receiver's stamps") {
  Encoder enc(kIds);
  EventAssembler a(kIds, {}, kPeriod);
  const hal::TimeNs t_rx = 2'000'000'123;  // floored to 2'000'000'000
  const AssembledItem it = a.process_frame(batch_frame(enc, 100, 8, 40), t_rx, hal::TimeSource::Hardware);
  REQUIRE(it.reject == Reject::None);
  REQUIRE(it.has_event);
  REQUIRE(it.event_count == 8);
  REQUIRE(it.events() == 8);
  std::vector<hal::InputEvent> seen;
  it.for_each_event([&](const hal::InputEvent& e) { seen.push_back(e); });
  REQUIRE(seen.size() == 8);
  for (int i = 0; i < 8; ++i) {
    INFO("sample " << i);
    CHECK(seen[i].kind == hal::InputEvent::Kind::Classical);
    CHECK(seen[i].classical.seq == 100u + static_cast<std::uint32_t>(i));
    CHECK(seen[i].classical.t == 2'000'000'000 - 40'000 - (7 - i) * kPeriod);
    CHECK(seen[i].classical.time_source == hal::TimeSource::Hardware);
    CHECK(it.event_at(static_cast<std::size_t>(i)).classical.seq == seen[i].classical.seq);
  }
  CHECK(a.decode_counters().batch_samples == 8);
  CHECK(a.frames_processed() == 1);
}

TEST_CASE("batch frames rank with classical frames and a rejected batch has no event") {
  Encoder enc(kIds);
  EventAssembler a(kIds, {}, kPeriod);
  CanFrame bad = batch_frame(enc, 0, 4, 0);
  bad.data[bad.dlc - 1] ^= 1;
  GpioEdge e{};
  e.t = 5'000'000;
  e.type = EdgeType::Rising;
  // Same time: the batch frame (rank 0) goes before the edge (rank 1), the
  // readout-like unknown frame (rank 2) after it.
  CanFrame other{};
  other.id = 0x300;
  other.dlc = 8;
  REQUIRE(a.push_frame(other, 5'000'000, hal::TimeSource::Kernel));
  REQUIRE(a.push_edge(e));
  REQUIRE(a.push_frame(bad, 5'000'000, hal::TimeSource::Kernel));
  CHECK(order_rank(kIds, false, bad) == 0);
  AssembledItem it;
  REQUIRE(a.pop_all(it));
  CHECK(it.frame.id == kIds.classical_batch);
  CHECK(it.reject == Reject::BadCrc);
  CHECK_FALSE(it.has_event);
  CHECK(it.events() == 0);
  REQUIRE(a.pop_all(it));
  CHECK(it.kind == AssembledItem::Kind::Edge);
  CHECK(it.events() == 1);  // the trigger
  REQUIRE(a.pop_all(it));
  CHECK(it.reject == Reject::UnknownId);
}

TEST_CASE("the wire feed packs consecutive samples into batch frames in time order") {
  Script src;
  const hal::TimeNs t0 = 1'000'000'000;
  for (std::uint32_t k = 0; k < 10; ++k) src.sample(t0 + k * kPeriod, k);  // 0..9
  src.readout(t0 + 9 * kPeriod + 10'000, 0);                                  // before batch 2 is sent
  for (std::uint32_t k = 12; k < 15; ++k) src.sample(t0 + k * kPeriod, k);   // counter break at 12
  WireOptions opt;
  opt.batch = 4;
  opt.batch_age_us = 20;
  WireFeed feed(src, kIds, "gpiochip0", 0, opt);
  std::vector<WireItem> w;
  WireItem wi;
  while (feed.next(wi)) w.push_back(wi);
  // Batches 0-3 and 4-7; 8-9 is cut by the counter break at 12 and sent at
  // 9's time + 20 us, after the readout (9's time + 10 us); 12-14 at the end.
  REQUIRE(w.size() == 5);
  auto first_seq = [](const WireItem& x) { return x.frame.data[0] | (x.frame.data[1] << 8); };
  auto count = [](const WireItem& x) { return x.frame.data[2] & 0x0F; };
  CHECK(first_seq(w[0]) == 0);
  CHECK(count(w[0]) == 4);
  CHECK(w[0].t == t0 + 3 * kPeriod + 20'000);
  CHECK(first_seq(w[1]) == 4);
  CHECK(count(w[1]) == 4);
  CHECK(w[2].frame.id == kIds.readout[0]);
  CHECK(first_seq(w[3]) == 8);
  CHECK(count(w[3]) == 2);
  CHECK(w[3].t == t0 + 9 * kPeriod + 20'000);
  CHECK(first_seq(w[4]) == 12);
  CHECK(count(w[4]) == 3);  // the rest at the end of the source
  for (std::size_t i = 0; i < w.size(); ++i) {
    if (w[i].frame.id == kIds.classical_batch) {
      CHECK(is_fd(w[i].frame));
      CHECK(w[i].frame.dlc == batch_frame_length(count(w[i])));
    }
    if (i > 0) CHECK(w[i].t >= w[i - 1].t);
  }
  // Received, the batches give the samples back with their own times.
  EventAssembler a(kIds, {}, kPeriod);
  std::vector<hal::ClassicalSample> got;
  for (const WireItem& x : w) {
    receive(a, x, [&](const AssembledItem& it) {
      it.for_each_event([&](const hal::InputEvent& e) {
        if (e.kind == hal::InputEvent::Kind::Classical) got.push_back(e.classical);
      });
    });
  }
  REQUIRE(got.size() == 13);
  for (const hal::ClassicalSample& s : got) CHECK(s.t == t0 + static_cast<hal::TimeNs>(s.seq) * kPeriod);
  CHECK(a.decode_counters().classical_gaps == 2);  // 10, 11
}

TEST_CASE("without batching the wire feed sends one classical frame per sample") {
  Script src;
  for (std::uint32_t k = 0; k < 3; ++k) src.sample(1'000'000 + k * kPeriod, k);
  WireFeed feed(src, kIds);
  WireItem wi;
  int n = 0;
  while (feed.next(wi)) {
    CHECK(wi.frame.id == kIds.classical);
    CHECK_FALSE(is_fd(wi.frame));
    ++n;
  }
  CHECK(n == 3);
}
