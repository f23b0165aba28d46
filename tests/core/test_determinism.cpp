// Determinism: the same events give the same output bits, whichever entry
// point delivers them, and a byte-level replay of the recorded events into a
// fresh engine reproduces them.
#include <catch2/catch.hpp>

#include <bit>
#include <cstring>
#include <vector>

#include "engine_helpers.hpp"
#include "qfusion/core/engine.hpp"
#include "bit_equal.hpp"
#include "recording_sink.hpp"

using namespace qfusion::core;
using namespace qfusion::testsupport;
namespace hal = qfusion::hal;

namespace {

GenConfig faulty_300s(std::uint64_t seed) {
  GenConfig g = clean_gen(300.0, seed);
  g.amp = 0.3;  // sweeps ~5 rad: some shots near peaks, some rejected
  g.faults.classical_nonfinite = 0.002;
  g.faults.classical_range = 0.002;
  g.faults.classical_backwards = 0.002;
  g.faults.classical_saturated = 0.002;
  g.faults.classical_seq_skip = 0.002;
  g.faults.trigger_glitch = 0.03;
  g.faults.trigger_backwards = 0.03;
  g.faults.readout_missing = 0.05;
  g.faults.readout_late = 0.03;
  g.faults.readout_duplicate = 0.03;
  g.faults.readout_no_trigger = 0.03;
  g.faults.readout_bad_channel = 0.03;
  g.faults.readout_bad_signal = 0.03;
  return g;
}

template <class T>
std::size_t first_difference(const std::vector<T>& a, const std::vector<T>& b) {
  const std::size_t n = std::min(a.size(), b.size());
  for (std::size_t i = 0; i < n; ++i)
    if (!same_bits(a[i], b[i])) return i;
  return a.size() == b.size() ? static_cast<std::size_t>(-1) : n;
}

void feed_typed(Engine& e, const std::vector<hal::InputEvent>& evs) {
  for (const hal::InputEvent& ev : evs) {
    switch (ev.kind) {
      case hal::InputEvent::Kind::Classical: e.on_classical(ev.classical); break;
      case hal::InputEvent::Kind::Trigger: e.on_trigger(ev.trigger); break;
      case hal::InputEvent::Kind::Readout: e.on_readout(ev.readout); break;
    }
  }
}

// A minimal binary log: each event serialised field by field.
std::vector<unsigned char> record(const std::vector<hal::InputEvent>& evs) {
  std::vector<unsigned char> log;
  auto put = [&log](const auto& v) {
    unsigned char buf[sizeof(v)];
    std::memcpy(buf, &v, sizeof(v));
    log.insert(log.end(), buf, buf + sizeof(v));
  };
  for (const hal::InputEvent& e : evs) {
    put(e.kind);
    switch (e.kind) {
      case hal::InputEvent::Kind::Classical:
        put(e.classical.t), put(e.classical.accel), put(e.classical.seq), put(e.classical.status),
            put(e.classical.time_source);
        break;
      case hal::InputEvent::Kind::Trigger:
        put(e.trigger.t), put(e.trigger.seq), put(e.trigger.time_source);
        break;
      case hal::InputEvent::Kind::Readout:
        put(e.readout.t_rx), put(e.readout.seq), put(e.readout.channel), put(e.readout.signal),
            put(e.readout.atoms);
        break;
    }
  }
  return log;
}

std::vector<hal::InputEvent> replay(const std::vector<unsigned char>& log) {
  std::vector<hal::InputEvent> evs;
  std::size_t pos = 0;
  auto get = [&](auto& v) {
    std::memcpy(&v, log.data() + pos, sizeof(v));
    pos += sizeof(v);
  };
  while (pos < log.size()) {
    hal::InputEvent e{};
    get(e.kind);
    switch (e.kind) {
      case hal::InputEvent::Kind::Classical:
        get(e.classical.t), get(e.classical.accel), get(e.classical.seq), get(e.classical.status),
            get(e.classical.time_source);
        break;
      case hal::InputEvent::Kind::Trigger:
        get(e.trigger.t), get(e.trigger.seq), get(e.trigger.time_source);
        break;
      case hal::InputEvent::Kind::Readout:
        get(e.readout.t_rx), get(e.readout.seq), get(e.readout.channel), get(e.readout.signal),
            get(e.readout.atoms);
        break;
    }
    evs.push_back(e);
  }
  return evs;
}

}  // namespace

TEST_CASE("two engines fed the same 300 s give bit-identical outputs and so does a replay", "[determinism]") {
  for (Mode mode : {Mode::QFusion, Mode::Paper}) {
    DYNAMIC_SECTION((mode == Mode::QFusion ? "qfusion" : "paper")) {
      const Generated gen = generate(faulty_300s(201));
      EngineConfig cfg = mode == Mode::Paper ? paper_config() : EngineConfig{};
      cfg.filter.estimate_scale_factor = mode == Mode::QFusion;
      REQUIRE(validate(cfg).ok);

      RecordingSink sa, sb, sc;
      Engine a(cfg, sa), b(cfg, sb);
      for (const hal::InputEvent& e : gen.events) a.on_event(e);
      feed_typed(b, gen.events);
      a.flush();
      b.flush();
      REQUIRE(sa.fused.size() > 50000);
      REQUIRE(sa.shots.size() > 250);
      CHECK(sa.fused.size() == sb.fused.size());
      CHECK(sa.shots.size() == sb.shots.size());
      CHECK(first_difference(sa.fused, sb.fused) == static_cast<std::size_t>(-1));
      CHECK(first_difference(sa.shots, sb.shots) == static_cast<std::size_t>(-1));

      const std::vector<unsigned char> log = record(gen.events);
      const std::vector<hal::InputEvent> back = replay(log);
      REQUIRE(back.size() == gen.events.size());
      Engine c(cfg, sc);
      for (const hal::InputEvent& e : back) c.on_event(e);
      c.flush();
      CHECK(first_difference(sa.fused, sc.fused) == static_cast<std::size_t>(-1));
      CHECK(first_difference(sa.shots, sc.shots) == static_cast<std::size_t>(-1));

      // Same digest from the non-allocating sink (used by the allocation test).
      HashingSink ha, hc;
      for (const hal::FusedOutput& o : sa.fused) ha.on_fused(o);
      for (const hal::ShotStatus& s : sa.shots) ha.on_shot(s);
      Engine d(cfg, hc);
      for (const hal::InputEvent& e : back) d.on_event(e);
      d.flush();
      CHECK(ha.fused_hash.digest() == hc.fused_hash.digest());
      CHECK(ha.shot_hash.digest() == hc.shot_hash.digest());
      CHECK(a.counters().shots_total() == c.counters().shots_total());
      // the comparison can fail: a different seed gives different bits
      RecordingSink se;
      Engine e2(cfg, se);
      for (const hal::InputEvent& e : generate(faulty_300s(202)).events) e2.on_event(e);
      e2.flush();
      CHECK(first_difference(sa.fused, se.fused) != static_cast<std::size_t>(-1));
    }
  }
}
