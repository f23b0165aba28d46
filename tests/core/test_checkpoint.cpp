// Engine checkpoints: the byte format round-trips bit-exactly, every kind of
// damage is detected, incompatible configurations are named, and restoring a
// snapshot continues an engine bit for bit.
#include <catch2/catch.hpp>

#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "engine_helpers.hpp"
#include "qfusion/core/checkpoint.hpp"
#include "qfusion/core/dmath.hpp"
#include "qfusion/core/engine.hpp"
#include "bit_equal.hpp"
#include "recording_sink.hpp"

using namespace qfusion::core;
using namespace qfusion::testsupport;
namespace hal = qfusion::hal;

namespace {

using Buf = std::vector<std::uint8_t>;

Buf encode(const EngineSnapshot& s) {
  Buf b(kCheckpointSize);
  REQUIRE(encode_checkpoint(s, b.data(), b.size()));
  return b;
}

// Rewrites the CRC so a deliberate edit is seen by the later checks.
void reseal(Buf& b) {
  const std::uint32_t c = crc32(b.data(), kCheckpointSize - 4);
  for (int i = 0; i < 4; ++i) b[kCheckpointSize - 4 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(c >> (8 * i));
}

EngineConfig sf_config() {
  EngineConfig cfg;
  cfg.filter.estimate_scale_factor = true;
  return cfg;
}

// A snapshot of a real engine after 60 s (so every field is non-trivial).
EngineSnapshot real_snapshot(const EngineConfig& cfg = sf_config()) {
  GenConfig g = clean_gen(60.0, 11);
  g.scale_factor = cfg.filter.estimate_scale_factor ? 3e-4 : 0.0;
  const Generated gen = generate(g);
  RecordingSink sink;
  Engine e(cfg, sink);
  for (const hal::InputEvent& ev : gen.events) e.on_event(ev);
  EngineSnapshot s;
  e.snapshot(s);
  s.wall_ns = 1'765'000'000'123'456'789;
  s.sequence = 42;
  return s;
}

template <class T>
std::size_t mismatches(const std::vector<T>& a, std::size_t from, const std::vector<T>& b) {
  if (a.size() - from != b.size()) return static_cast<std::size_t>(-1);
  std::size_t n = 0;
  for (std::size_t i = 0; i < b.size(); ++i) n += same_bits(a[from + i], b[i]) ? 0 : 1;
  return n;
}

}  // namespace

TEST_CASE("crc32 is the IEEE CRC-32 (check value of \"123456789\")", "[checkpoint]") {
  const char* s = "123456789";
  CHECK(crc32(reinterpret_cast<const std::uint8_t*>(s), 9) == 0xCBF43926u);
  CHECK(crc32(nullptr, 0) == 0u);
}

TEST_CASE("a checkpoint round-trips bit-exactly", "[checkpoint]") {
  const EngineSnapshot s = real_snapshot();
  REQUIRE(s.shots_accepted > 40);
  REQUIRE(s.x[state::kScale] != 0.0);  // the scale factor is estimated
  const Buf b = encode(s);
  EngineSnapshot d;
  REQUIRE(decode_checkpoint(b.data(), b.size(), d) == CheckpointStatus::Ok);
  CHECK(encode(d) == b);
  for (int i = 0; i < state::kCount; ++i) {
    CHECK(std::bit_cast<std::uint64_t>(d.x[i]) == std::bit_cast<std::uint64_t>(s.x[i]));
    for (int j = 0; j < state::kCount; ++j) {
      const int k = state::flat(i, j);
      CHECK(std::bit_cast<std::uint64_t>(d.P[k]) == std::bit_cast<std::uint64_t>(s.P[k]));
    }
  }
  CHECK(d.wall_ns == s.wall_ns);
  CHECK(d.sequence == 42u);
  CHECK(d.filter_t_ns == s.filter_t_ns);
  CHECK(d.last_fringe == s.last_fringe);
  CHECK(d.last_classical_seq == s.last_classical_seq);
  CHECK(d.nav_v == s.nav_v);
  CHECK(d.config_hash == identity_hash(identity_of(sf_config())));
  CHECK(b.size() == kCheckpointSize);
  // A buffer that is too small is refused, not overrun.
  Buf small(kCheckpointSize - 1);
  CHECK_FALSE(encode_checkpoint(s, small.data(), small.size()));
}

TEST_CASE("every single-bit flip is detected and classified by region", "[checkpoint]") {
  const Buf good = encode(real_snapshot());
  int by_region[4] = {};  // magic, version, size, rest (CRC)
  for (std::size_t i = 0; i < good.size(); ++i) {
    for (int bit = 0; bit < 8; ++bit) {
      Buf b = good;
      b[i] = static_cast<std::uint8_t>(b[i] ^ (1u << bit));
      EngineSnapshot d;
      d.sequence = 7;
      const CheckpointStatus st = decode_checkpoint(b.data(), b.size(), d);
      CheckpointStatus want = CheckpointStatus::BadCrc;
      int region = 3;
      if (i < 8) want = CheckpointStatus::BadMagic, region = 0;
      else if (i < 12) want = CheckpointStatus::BadVersion, region = 1;
      else if (i < 16) want = CheckpointStatus::BadSize, region = 2;
      if (st != want) FAIL("byte " << i << " bit " << bit << ": " << to_string(st));
      CHECK(d.sequence == 7u);  // never written on failure
      by_region[region]++;
    }
  }
  CHECK(by_region[0] == 64);
  CHECK(by_region[3] == static_cast<int>((kCheckpointSize - 16) * 8));
}

TEST_CASE("every byte value change, truncation and extension is detected", "[checkpoint]") {
  const Buf good = encode(real_snapshot());
  EngineSnapshot d;
  for (std::size_t i = 0; i < good.size(); ++i) {
    for (std::uint8_t v : {std::uint8_t{0x00}, std::uint8_t{0xFF}, static_cast<std::uint8_t>(good[i] + 1)}) {
      if (v == good[i]) continue;
      Buf b = good;
      b[i] = v;
      if (decode_checkpoint(b.data(), b.size(), d) == CheckpointStatus::Ok) FAIL("byte " << i << " = " << int(v));
    }
  }
  for (std::size_t n = 0; n < good.size(); ++n) {
    const CheckpointStatus st = decode_checkpoint(good.data(), n, d);
    if (st != CheckpointStatus::Truncated) FAIL("length " << n << ": " << to_string(st));
  }
  Buf longer = good;
  longer.push_back(0);
  CHECK(decode_checkpoint(longer.data(), longer.size(), d) == CheckpointStatus::TooLong);
  const char text[] = "not a checkpoint at all, just some text of any length";
  CHECK(decode_checkpoint(reinterpret_cast<const std::uint8_t*>(text), sizeof text, d) == CheckpointStatus::BadMagic);
  Buf zeros(kCheckpointSize, 0);
  CHECK(decode_checkpoint(zeros.data(), zeros.size(), d) == CheckpointStatus::BadMagic);
}

TEST_CASE("another format version or size is refused even with a matching CRC", "[checkpoint]") {
  const Buf good = encode(real_snapshot());
  EngineSnapshot d;
  Buf v2 = good;
  v2[8] = 2;
  reseal(v2);
  CHECK(decode_checkpoint(v2.data(), v2.size(), d) == CheckpointStatus::BadVersion);
  Buf sz = good;
  sz[12] = static_cast<std::uint8_t>(sz[12] + 8);
  reseal(sz);
  CHECK(decode_checkpoint(sz.data(), sz.size(), d) == CheckpointStatus::BadSize);
}

TEST_CASE("impossible values are refused even with a matching CRC", "[checkpoint]") {
  const EngineSnapshot good = real_snapshot();
  EngineSnapshot d;
  auto refused = [&](EngineSnapshot s) {
    const Buf b = encode(s);
    return decode_checkpoint(b.data(), b.size(), d) == CheckpointStatus::BadValue;
  };
  EngineSnapshot s = good;
  s.x[state::kConstBias] = std::nan("");
  CHECK(refused(s));
  s = good;
  s.P[state::flat(state::kScale, state::kScale)] = std::numeric_limits<double>::infinity();
  CHECK(refused(s));
  s = good;
  s.P[state::flat(state::kGmBias, state::kGmBias)] = -1e-12;  // negative variance
  CHECK(refused(s));
  s = good;
  s.P[state::flat(state::kConstBias, state::kGmBias)] =
      s.P[state::flat(state::kGmBias, state::kConstBias)] * 2.0 + 1e-9;  // asymmetric
  CHECK(refused(s));
  s = good;
  s.filter_started = 2;
  CHECK(refused(s));
  s = good;
  s.identity.channels = 3;
  s.config_hash = identity_hash(s.identity);
  CHECK(refused(s));
  s = good;
  s.config_hash ^= 1u;  // hash does not match the identity
  CHECK(refused(s));
  s = good;
  s.nav_v = std::nan("");
  CHECK(refused(s));
  CHECK_FALSE(refused(good));
}

TEST_CASE("an incompatible configuration is named and the engine left unchanged", "[checkpoint]") {
  const EngineSnapshot s = real_snapshot();
  CHECK(check_compatible(s, sf_config()).ok);
  struct Case {
    const char* field;
    void (*edit)(EngineConfig&);
  };
  const Case cases[] = {
      {"engine.mode", [](EngineConfig& c) { c.mode = Mode::Paper; }},
      {"engine.filter.estimate_scale_factor", [](EngineConfig& c) { c.filter.estimate_scale_factor = false; }},
      {"engine.atom.channels", [](EngineConfig& c) { c.atom.channels = 2; }},
      {"engine.atom.half_interrogation_s", [](EngineConfig& c) { c.atom.half_interrogation_s = 2e-3; }},
      {"engine.atom.wavelength_m", [](EngineConfig& c) { c.atom.wavelength_m = 852e-9; }},
  };
  for (const Case& k : cases) {
    EngineConfig cfg = sf_config();
    k.edit(cfg);
    const CheckpointCompat c = check_compatible(s, cfg);
    CHECK_FALSE(c.ok);
    CHECK(std::string(c.field) == k.field);
    CHECK(c.checkpoint_value != c.config_value);
    RecordingSink sink;
    Engine e(cfg, sink);
    REQUIRE(e.configured());
    const double bias0 = e.filter().bias(), var0 = e.filter().bias_variance();
    CHECK_FALSE(e.resume(s, 0.0));
    CHECK_FALSE(e.restore(s));
    CHECK(e.filter().bias() == bias0);
    CHECK(e.filter().bias_variance() == var0);
  }
  // Parameters outside the identity (noise levels, gates) may change.
  EngineConfig tuned = sf_config();
  tuned.filter.innovation_gate_sigma = 4.0;
  tuned.classical.white_sigma = 2e-3;
  CHECK(check_compatible(s, tuned).ok);
}

TEST_CASE("restoring a snapshot continues the engine bit for bit", "[checkpoint]") {
  for (Mode mode : {Mode::QFusion, Mode::Paper}) {
    for (bool faults : {false, true}) {
      DYNAMIC_SECTION((mode == Mode::QFusion ? "qfusion" : "paper") << (faults ? " faults" : " clean")) {
        GenConfig g = clean_gen(200.0, 31);
        g.scale_factor = 2e-4;
        g.amp = 0.3;
        if (faults) {
          g.faults.classical_nonfinite = 0.002;
          g.faults.classical_seq_skip = 0.002;
          g.faults.readout_missing = 0.05;
          g.faults.readout_bad_signal = 0.03;
          g.faults.trigger_glitch = 0.03;
        }
        const Generated gen = generate(g);
        EngineConfig cfg = mode == Mode::Paper ? paper_config() : sf_config();
        RecordingSink whole;
        Engine a(cfg, whole);
        for (const hal::InputEvent& ev : gen.events) a.on_event(ev);
        a.flush();
        REQUIRE(whole.shots.size() > 150);

        // Restore points between shots (the shots close ~0.55 s into each
        // second, the next opens at 1.50 s): several, through the run.
        int restores = 0;
        for (double at : {20.85, 57.8, 101.9, 150.75}) {
          const hal::TimeNs t_cut = g.t_start_ns + static_cast<hal::TimeNs>(at * 1e9);
          std::size_t k = 0;
          while (k < gen.events.size() && event_time(gen.events[k]) < t_cut) ++k;
          RecordingSink before, after;
          Engine b(cfg, before);
          for (std::size_t i = 0; i < k; ++i) b.on_event(gen.events[i]);
          EngineSnapshot snap;
          b.snapshot(snap);
          if (snap.pending_shots != 0) continue;  // a late readout still open
          const Buf bytes = encode(snap);
          EngineSnapshot back;
          REQUIRE(decode_checkpoint(bytes.data(), bytes.size(), back) == CheckpointStatus::Ok);
          Engine c(cfg, after);
          REQUIRE(c.restore(back));
          for (std::size_t i = k; i < gen.events.size(); ++i) c.on_event(gen.events[i]);
          c.flush();
          REQUIRE(after.fused.size() > 1000);
          CHECK(mismatches(whole.fused, before.fused.size(), after.fused) == 0u);
          CHECK(mismatches(whole.shots, before.shots.size(), after.shots) == 0u);
          ++restores;
        }
        CHECK(restores >= 3);
      }
    }
  }
}

TEST_CASE("the bit-exact comparison can fail: a fresh engine differs", "[checkpoint]") {
  const Generated gen = generate(clean_gen(60.0, 31));
  RecordingSink whole, fresh;
  Engine a(sf_config(), whole);
  for (const hal::InputEvent& ev : gen.events) a.on_event(ev);
  std::size_t k = gen.events.size() / 2;
  RecordingSink before;
  Engine b(sf_config(), before);
  for (std::size_t i = 0; i < k; ++i) b.on_event(gen.events[i]);
  Engine c(sf_config(), fresh);  // no restore
  for (std::size_t i = k; i < gen.events.size(); ++i) c.on_event(gen.events[i]);
  CHECK(mismatches(whole.fused, before.fused.size(), fresh.fused) > 1000u);
}

TEST_CASE("resume after an outage: estimates kept, covariance propagated by the filter model", "[checkpoint]") {
  const EngineSnapshot s = real_snapshot();
  const EngineConfig cfg = sf_config();
  const double outage = 600.0;
  RecordingSink sink;
  Engine e(cfg, sink);
  REQUIRE(e.resume(s, outage));
  using state::flat;
  using state::kConstBias;
  using state::kGmBias;
  using state::kScale;
  CHECK(e.filter().bias() == s.x[kConstBias] + s.x[kGmBias] * std::exp(-outage / cfg.filter.gm_tau_s));
  CHECK(e.filter().scale_factor() == s.x[kScale]);
  // Gauss-Markov: var(t) = P11 e^{-2t/tau} + sigma^2 (1 - e^{-2t/tau}); the
  // random constant and the scale factor keep their variance.
  const double ee = std::exp(-2.0 * outage / cfg.filter.gm_tau_s);
  const double q = cfg.filter.gm_sigma * cfg.filter.gm_sigma;
  const BiasFilter::Mat& P = e.filter().covariance();
  CHECK(P(kGmBias, kGmBias) == Approx(s.P[flat(kGmBias, kGmBias)] * ee + q * (1.0 - ee)).epsilon(1e-12));
  CHECK(P(kConstBias, kConstBias) == s.P[flat(kConstBias, kConstBias)]);
  CHECK(P(kScale, kScale) == s.P[flat(kScale, kScale)]);
  CHECK(P(kGmBias, kGmBias) > s.P[flat(kGmBias, kGmBias)]);  // the outage inflated it
  const double b_resumed = e.filter().bias();

  // The next run: new time base (here 1000 s later on the monotonic clock),
  // the first output carries the restored bias and the last fringe, and says
  // that quantum aiding is missing until a shot is accepted.
  GenConfig g = clean_gen(30.0, 12);
  g.t_start_ns = 1000'000'000'000;
  g.scale_factor = 3e-4;
  const Generated gen = generate(g);
  for (const hal::InputEvent& ev : gen.events) e.on_event(ev);
  REQUIRE(!sink.fused.empty());
  CHECK(sink.fused.front().bias == b_resumed);
  CHECK(sink.fused.front().fringe == s.last_fringe);
  CHECK((sink.fused.front().flags & hal::fused_flags::kNoQuantumAiding) != 0);
  // The first shot after the restart is accepted with the restored bias.
  REQUIRE(!sink.shots.empty());
  CHECK(sink.shots.front().decision == hal::ShotDecision::Accepted);
  CHECK((sink.fused.back().flags & hal::fused_flags::kNoQuantumAiding) == 0);
}

TEST_CASE("a resumed engine starts converged while a fresh one has to relearn", "[checkpoint]") {
  // Without scale-factor estimation (with it, b and s are told apart only
  // slowly at a near-constant a). The snapshot's bias sigma after 60 shots
  // is about sqrt(sigma_q^2 + sigma_c^2) / sqrt(60) = 1.5e-3 / 7.7 = 2e-4;
  // a fresh filter starts at the 1e-2 prior and after the 3 shots of 3 s is
  // near 1.5e-3 / sqrt(3) = 8.7e-4: the resumed one is over 3 times better.
  const EngineConfig cfg;
  const EngineSnapshot s = real_snapshot(cfg);
  const Generated gen = generate(clean_gen(3.0, 13));
  RecordingSink rs, fs;
  Engine resumed(cfg, rs), fresh(cfg, fs);
  REQUIRE(resumed.resume(s, 5.0));
  for (const hal::InputEvent& ev : gen.events) {
    resumed.on_event(ev);
    fresh.on_event(ev);
  }
  REQUIRE(!rs.shots.empty());
  REQUIRE(!fs.shots.empty());
  const double sr = std::sqrt(resumed.filter().bias_variance());
  const double sf = std::sqrt(fresh.filter().bias_variance());
  INFO("resumed sigma " << sr << ", fresh " << sf);
  CHECK(sr * 3.0 < sf);
  CHECK(rs.shots.front().decision == hal::ShotDecision::Accepted);
}
