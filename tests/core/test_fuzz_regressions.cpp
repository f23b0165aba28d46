// Regression tests for what the fuzz_engine and fuzz_checkpoint targets found
// (docs/fuzzing.md). The inputs are also replayed by the fuzz preset from
// tests/fuzz/regressions/<target>/.
#include <catch2/catch.hpp>

#include <cstdint>
#include <limits>

#include "engine_helpers.hpp"
#include "qfusion/core/checkpoint.hpp"
#include "qfusion/core/engine.hpp"
#include "recording_sink.hpp"

using namespace qfusion;
using namespace qfusion::testsupport;

namespace {

constexpr hal::TimeNs kMax = std::numeric_limits<hal::TimeNs>::max();
constexpr hal::TimeNs kMin = std::numeric_limits<hal::TimeNs>::min();
constexpr hal::TimeNs kEdge = (hal::TimeNs{1} << 62) - 1;  // the engine's time range

hal::ShotTrigger trigger(hal::TimeNs t, std::uint32_t seq) {
  hal::ShotTrigger tr;
  tr.t = t;
  tr.seq = seq;
  return tr;
}

hal::ClassicalSample sample(hal::TimeNs t, std::uint32_t seq) {
  hal::ClassicalSample s;
  s.t = t;
  s.seq = seq;
  s.accel = 1.0;
  return s;
}

}  // namespace

// Finding 1: trig.t - last_trigger_t_ overflowed int64 (UBSan: signed
// integer overflow in Engine::on_trigger) for -8.36e18 followed by 5.65e18.
TEST_CASE("fuzz regression: hostile trigger times are dropped, not subtracted", "[engine][fuzz]") {
  RecordingSink sink;
  core::Engine e(core::EngineConfig{}, sink);
  REQUIRE(e.configured());
  e.on_trigger(trigger(-8358625901626831498, 0));
  e.on_trigger(trigger(5652580697185976639, 1));
  e.on_trigger(trigger(kMax, 2));
  CHECK(e.counters().triggers_received == 3);
  CHECK(e.counters().triggers_dropped_time == 3);
  CHECK(e.counters().triggers_accepted == 0);
  // A normal trigger afterwards is still accepted and closes as missing.
  e.on_trigger(trigger(1'000'000'000, 3));
  CHECK(e.counters().triggers_accepted == 1);
  e.flush();
  REQUIRE(sink.shots.size() == 1);
  CHECK(sink.shots[0].decision == hal::ShotDecision::MissingReadout);
  CHECK(all_finite(sink.shots[0]));
}

TEST_CASE("fuzz regression: classical samples and readouts beyond +-2^62 ns are refused and counted",
          "[engine][fuzz]") {
  RecordingSink sink;
  core::Engine e(core::EngineConfig{}, sink);
  e.on_classical(sample(kMin, 0));
  e.on_classical(sample(kMax, 1));
  CHECK(e.counters().classical_dropped_time == 2);
  CHECK(sink.fused.empty());

  // The edges of the range are accepted; their difference (2^63 - 2) fits.
  e.on_classical(sample(-kEdge, 2));
  e.on_classical(sample(kEdge, 3));
  CHECK(e.counters().classical_accepted == 2);
  CHECK(e.counters().classical_time_gaps == 1);
  REQUIRE(sink.fused.size() == 2);
  for (const auto& o : sink.fused) CHECK(all_finite(o));

  hal::ShotReadout r;
  r.t_rx = kMin;
  e.on_readout(r);
  r.t_rx = kMax;
  e.on_readout(r);
  CHECK(e.counters().readouts_received == 2);
  CHECK(e.counters().readouts_no_trigger == 2);
}

// Finding 3 (fuzz_checkpoint): a checkpoint with a valid CRC but values no
// engine produces was restored: a finite but huge bias (3.2e178) overflowed
// the resolver's int fringe number, a trigger time of -2^63 + 1 overflowed
// on_trigger's difference, a non-PSD covariance broke the filter invariant.
namespace {

core::EngineSnapshot plausible_snapshot() {
  const core::EngineConfig cfg{};
  core::EngineSnapshot s;
  s.identity = core::identity_of(cfg);
  s.config_hash = core::identity_hash(s.identity);
  // A fresh fringe estimate on the one channel (fringe_tracker.hpp): the
  // configured fringe, the configured sigmas.
  core::FringeSnapshot& f = s.fringe[0];
  f.x[0] = f.offset = cfg.atom.offset;
  f.x[1] = f.contrast = cfg.atom.contrast;
  f.P[0] = f.var_offset = cfg.fringe.offset_sigma0 * cfg.fringe.offset_sigma0;
  f.P[5] = f.var_contrast = cfg.fringe.contrast_sigma0 * cfg.fringe.contrast_sigma0;
  f.P[10] = f.P[15] = cfg.fringe.rate_sigma0 * cfg.fringe.rate_sigma0;
  s.engine_t_ns = 5'000'000'000;
  s.x[core::state::kConstBias] = 2e-3;
  s.x[core::state::kGmBias] = 1e-3;
  // A converged filter: b_c and b_gm almost perfectly anti-correlated (only
  // their sum is observed), so P is PSD and nearly singular.
  const double v = 1e-6, c = -0.999999 * 1e-6;
  const double P[9] = {v, c, 0.0, c, v, 0.0, 0.0, 0.0, 1e-8};
  for (int i = 0; i < 9; ++i) s.P[i] = P[i];
  return s;
}

core::CheckpointStatus round_trip(const core::EngineSnapshot& s) {
  std::uint8_t buf[core::kCheckpointSize];
  REQUIRE(core::encode_checkpoint(s, buf, sizeof buf));
  core::EngineSnapshot out;
  return core::decode_checkpoint(buf, sizeof buf, out);
}

}  // namespace

TEST_CASE("fuzz regression: checkpoints with impossible magnitudes, times or covariance are refused",
          "[checkpoint][fuzz]") {
  const core::EngineSnapshot good = plausible_snapshot();
  REQUIRE(round_trip(good) == core::CheckpointStatus::Ok);

  core::EngineSnapshot s = good;
  s.x[core::state::kConstBias] = 3.241809038188276e+178;
  CHECK(round_trip(s) == core::CheckpointStatus::BadValue);
  s = good;
  s.x[core::state::kScale] = -1.0;  // 1 + s = 0
  CHECK(round_trip(s) == core::CheckpointStatus::BadValue);
  s = good;
  s.P[core::state::flat(core::state::kConstBias, core::state::kConstBias)] = 1e7;  // a bias sigma above the classical range
  CHECK(round_trip(s) == core::CheckpointStatus::BadValue);
  s = good;
  s.have_trigger = 1;
  s.last_trigger_t_ns = kMin + 1;
  CHECK(round_trip(s) == core::CheckpointStatus::BadValue);
  s = good;
  s.nav_v = 1e300;
  CHECK(round_trip(s) == core::CheckpointStatus::BadValue);
  s = good;
  const double not_psd[9] = {1e-4, 2e-4, 0.0, 2e-4, 1e-4, 0.0, 0.0, 0.0, 1e-6};  // eigenvalue -1e-4
  for (int i = 0; i < 9; ++i) s.P[i] = not_psd[i];
  CHECK(round_trip(s) == core::CheckpointStatus::BadValue);
  s = good;
  s.P[1] = s.P[3] = 1e-6;  // a zero diagonal with a non-zero correlation
  s.P[0] = 0.0;
  CHECK(round_trip(s) == core::CheckpointStatus::BadValue);

  // The all-zero covariance (a fresh snapshot type) and the edges stay valid.
  s = good;
  for (double& p : s.P) p = 0.0;
  s.last_classical_t_ns = kEdge;
  s.nav_t_ns = -kEdge;
  CHECK(round_trip(s) == core::CheckpointStatus::Ok);
}
