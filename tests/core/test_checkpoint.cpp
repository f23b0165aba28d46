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

#include "checkpoint_helpers.hpp"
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
  // The fringe estimate and the stamp-jitter estimators, every bit; the
  // snapshot is of an engine that has run them (not a default state).
  REQUIRE(s.identity.estimate_fringe == 1);
  const FringeSnapshot &fs = s.fringe[0], &fd = d.fringe[0];
  REQUIRE(fs.started == 1);
  REQUIRE(fs.P[5] > 0.0);
  REQUIRE(s.classical_jitter.n > 16);
  REQUIRE(s.trigger_jitter.n > 16);
  for (int i = 0; i < 4; ++i) CHECK(same_bits(fd.x[i], fs.x[i]));
  for (int i = 0; i < 16; ++i) CHECK(same_bits(fd.P[i], fs.P[i]));
  CHECK(fd.started == fs.started);
  CHECK(same_bits(fd.t_s, fs.t_s));
  const double in_use_s[] = {fs.offset, fs.contrast, fs.var_offset, fs.var_contrast, fs.cov};
  const double in_use_d[] = {fd.offset, fd.contrast, fd.var_offset, fd.var_contrast, fd.cov};
  for (int i = 0; i < 5; ++i) CHECK(same_bits(in_use_d[i], in_use_s[i]));
  const auto same_jitter = [](const JitterSnapshot& u, const JitterSnapshot& v) {
    return u.n == v.n && same_bits(u.mean_s, v.mean_s) && same_bits(u.var_s2, v.var_s2);
  };
  REQUIRE(s.classical_jitter.var_s2 > 0.0);
  REQUIRE(s.trigger_jitter.var_s2 > 0.0);
  CHECK(same_jitter(d.classical_jitter, s.classical_jitter));
  CHECK(same_jitter(d.trigger_jitter, s.trigger_jitter));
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
  Buf v3 = good;
  v3[8] = static_cast<std::uint8_t>(kCheckpointVersion + 1);
  reseal(v3);
  CHECK(decode_checkpoint(v3.data(), v3.size(), d) == CheckpointStatus::BadVersion);
  // Files of the previous formats, as an older qfusiond wrote them, CRC
  // intact (version 1: 261 bytes, payload 241, no fringe estimate or stamp
  // jitter; version 2: no window smoother): named as another version, not
  // as truncated or damaged.
  REQUIRE(kCheckpointVersion == 3);
  const std::uint32_t v2_payload =
      static_cast<std::uint32_t>(kCheckpointPayload - kSmootherSnapshotBytes - kPhaseSnapshotBytes);
  for (const auto& [version, payload] : {std::pair{1u, 241u}, std::pair{2u, v2_payload}}) {
    Buf old(good.begin(), good.begin() + 8);
    for (std::uint32_t w : {version, payload}) {
      for (int i = 0; i < 4; ++i) old.push_back(static_cast<std::uint8_t>(w >> (8 * i)));
    }
    old.insert(old.end(), good.begin() + 16, good.begin() + 16 + payload);
    const std::uint32_t c = crc32(old.data(), old.size());
    for (int i = 0; i < 4; ++i) old.push_back(static_cast<std::uint8_t>(c >> (8 * i)));
    REQUIRE(old.size() == 16u + payload + 4u);
    CHECK(decode_checkpoint(old.data(), old.size(), d) == CheckpointStatus::BadVersion);
  }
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

  // The fringe estimate (tracked on channel 0 only) and the stamp jitter.
  using FS = FringeSnapshot;
  const auto fringe_refused = [&](void (*edit)(FS&)) {
    EngineSnapshot t = good;
    edit(t.fringe[0]);
    return refused(t);
  };
  CHECK(fringe_refused([](FS& f) { f.x[1] = std::nan(""); }));
  CHECK(fringe_refused([](FS& f) { f.P[15] = -1e-12; }));                    // negative variance
  CHECK(fringe_refused([](FS& f) { f.P[1] = f.P[4] + 1e-9; }));              // asymmetric
  CHECK(fringe_refused([](FS& f) { f.P[1] = f.P[4] = 2.0 * std::sqrt(f.P[0] * f.P[5]); }));  // |rho| = 2
  CHECK(fringe_refused([](FS& f) { f.x[1] = 0.0; }));                        // no fringe to invert
  CHECK(fringe_refused([](FS& f) { f.contrast = 0.0; }));
  CHECK(fringe_refused([](FS& f) { f.contrast = 1.6; }));
  CHECK(fringe_refused([](FS& f) { f.offset = -1.01; }));
  CHECK(fringe_refused([](FS& f) { f.x[2] = 2.0; }));                        // a rate of 2 per s
  CHECK(fringe_refused([](FS& f) { f.var_contrast = -1e-12; }));
  CHECK(fringe_refused([](FS& f) { f.cov = 2.0 * std::sqrt(f.var_offset * f.var_contrast); }));
  CHECK(fringe_refused([](FS& f) { f.started = 2; }));
  CHECK(fringe_refused([](FS& f) { f.t_s = std::numeric_limits<double>::infinity(); }));
  s = good;
  s.fringe[1].x[1] = 1.0;  // a channel this configuration does not have
  CHECK(refused(s));
  s = good;
  s.identity.mode = static_cast<std::uint8_t>(Mode::Paper);  // paper mode tracks no fringe
  s.config_hash = identity_hash(s.identity);
  CHECK(refused(s));
  s = good;
  s.classical_jitter.n = -1;
  CHECK(refused(s));
  s = good;
  s.trigger_jitter.var_s2 = -1e-18;
  CHECK(refused(s));
  s = good;
  s.classical_jitter.mean_s = std::nan("");
  CHECK(refused(s));
  CHECK_FALSE(refused(good));
  // A fringe block is refused where it does not belong: without tracking,
  // all zero is the only valid one.
  EngineConfig no_track = sf_config();
  no_track.fringe.estimate = false;
  s = real_snapshot(no_track);
  CHECK_FALSE(refused(s));
  s.fringe[0].x[1] = 1.0;
  CHECK(refused(s));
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
      {"engine.fringe.estimate", [](EngineConfig& c) { c.fringe.estimate = false; }},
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
    const double contrast0 = e.atom_model(0).contrast();
    CHECK_FALSE(e.resume(s, 0.0));
    CHECK_FALSE(e.restore(s));
    CHECK(e.filter().bias() == bias0);
    CHECK(e.filter().bias_variance() == var0);
    CHECK(e.atom_model(0).contrast() == contrast0);
  }
  // Parameters outside the identity (noise levels, gates) may change.
  EngineConfig tuned = sf_config();
  tuned.filter.innovation_gate_sigma = 4.0;
  tuned.classical.white_sigma = 2e-3;
  tuned.fringe.drift_sigma = 2e-4;
  tuned.classical.timestamp_sigma_s = 1e-5;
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
        // Jittered stamps: the stamp-jitter estimators carry state.
        const std::vector<hal::InputEvent> events = jittered(generate(g).events, 20.0, 20.0);
        EngineConfig cfg = mode == Mode::Paper ? paper_config() : sf_config();
        // The output blend's bias is not in the checkpoint: a restored
        // engine restarts it at the filter's (the next test case).
        cfg.filter.output_bias_tau_s = 0.0;
        REQUIRE(identity_of(cfg).estimate_fringe == (mode == Mode::QFusion ? 1 : 0));
        RecordingSink whole;
        Engine a(cfg, whole);
        for (const hal::InputEvent& ev : events) a.on_event(ev);
        a.flush();
        REQUIRE(whole.shots.size() > 150);

        // Restore points between shots (the shots close ~0.55 s into each
        // second, the next opens at 1.50 s): several, through the run.
        int restores = 0;
        for (double at : {20.85, 57.8, 101.9, 150.75}) {
          const hal::TimeNs t_cut = g.t_start_ns + static_cast<hal::TimeNs>(at * 1e9);
          std::size_t k = 0;
          while (k < events.size() && event_time(events[k]) < t_cut) ++k;
          RecordingSink before, after;
          Engine b(cfg, before);
          for (std::size_t i = 0; i < k; ++i) b.on_event(events[i]);
          EngineSnapshot snap;
          b.snapshot(snap);
          if (snap.pending_shots != 0) continue;  // a late readout still open
          if (mode == Mode::QFusion) REQUIRE(snap.fringe[0].started == 1);
          // The stamps' jitter is learnt for qfusion's prior only.
          if (mode == Mode::QFusion) REQUIRE(snap.classical_jitter.var_s2 > 0.0);
          if (mode == Mode::Paper) REQUIRE(snap.classical_jitter.n == 0);
          const Buf bytes = encode(snap);
          EngineSnapshot back;
          REQUIRE(decode_checkpoint(bytes.data(), bytes.size(), back) == CheckpointStatus::Ok);
          Engine c(cfg, after);
          REQUIRE(c.restore(back));
          // Every field restored: the restored engine's own snapshot is the
          // same bytes (but for the accepted-shot count: the counters start
          // at 0 in every engine).
          EngineSnapshot again;
          c.snapshot(again);
          CHECK(again.shots_accepted == 0u);
          again.shots_accepted = snap.shots_accepted;
          CHECK(encode(again) == bytes);
          for (std::size_t i = k; i < events.size(); ++i) c.on_event(events[i]);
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

TEST_CASE("with the output blend on a restore continues the blend bit for bit",
          "[checkpoint][output_blend]") {
  GenConfig g = clean_gen(200.0, 31);
  g.scale_factor = 2e-4;
  g.amp = 0.3;
  const std::vector<hal::InputEvent> events = generate(g).events;
  EngineConfig cfg = sf_config();
  const double tau = cfg.filter.output_bias_tau_s;
  REQUIRE(tau > 0.0);  // the default blends
  cfg.filter.converged_sigma = 1.0;  // from the first shot on (it waits for a converged filter)
  RecordingSink whole, before, after;
  Engine a(cfg, whole);
  for (const hal::InputEvent& ev : events) a.on_event(ev);
  const hal::TimeNs t_cut = g.t_start_ns + static_cast<hal::TimeNs>(57.8 * 1e9);
  std::size_t k = 0;
  while (k < events.size() && event_time(events[k]) < t_cut) ++k;
  Engine b(cfg, before);
  for (std::size_t i = 0; i < k; ++i) b.on_event(events[i]);
  EngineSnapshot snap;
  b.snapshot(snap);
  REQUIRE(snap.pending_shots == 0);
  Engine c(cfg, after);
  REQUIRE(c.restore(snap));
  for (std::size_t i = k; i < events.size(); ++i) c.on_event(events[i]);
  REQUIRE(after.fused.size() > 1000);
  CHECK(mismatches(whole.shots, before.shots.size(), after.shots) == 0u);
  REQUIRE(whole.fused.size() - before.fused.size() == after.fused.size());
  // The blended bias is in the snapshot: every output continues exactly,
  // while the blend is running (the filter converged from the first shot).
  CHECK(snap.blend_have == 1);
  CHECK(mismatches(whole.fused, before.fused.size(), after.fused) == 0u);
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
