// Fuzz target: core::Engine fed arbitrary event sequences.
//
// Input: byte 0 picks a valid configuration (bit 0 paper mode, bit 1 two
// channels, bit 2 dual "switch", bit 3 scale-factor estimation, bit 4 the
// paper preset); then events, each
//   op     u8   bits 0-1 kind (0 classical, 1 trigger, 2 readout, 3 flush)
//               bit 2 absolute time (i64) instead of a delta (i16 x 0.1 ms)
//               bit 3 raw value (the 8 bytes of a double: NaN, inf, huge)
//                     instead of a scaled i16
//               bit 4 raw atom number (double) instead of u16
//               bit 5 raw seq (u32) instead of a u8 step
//               bits 6-7 time source
//   time   i64 or i16, value f64 or i16, [atoms f64 or u16], seq u32 or u8,
//   then classical: status u8; readout: channel u8 (0..3: 2 and 3 invalid).
// Missing bytes read as 0, so every input is a valid sequence.
//
// Invariants, after every event and after the final flush():
//   * every FusedOutput and ShotStatus field finite (margin too; none of
//     them has a NaN sentinel), flags only the defined bits, decisions in
//     range, fused times strictly increasing, shots closed in trigger order;
//   * the filter covariance finite, symmetric and positive semi-definite
//     (diagonal >= 0, smallest eigenvalue >= -1e-9 of the largest);
//   * the counters add up as core/counters.hpp documents, the sink saw one
//     output per counted sample and shot, and at most kMaxPendingShots are
//     open (none after flush()).
#include <cstddef>
#include <cstdint>

#include "engine_checks.hpp"

using namespace qfusion;
using fuzz::Bytes;
using fuzz::CheckingSink;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  Bytes in(data, size);
  const core::EngineConfig cfg = fuzz::make_config(in.u8());
  QF_FUZZ_CHECK(core::validate(cfg).ok, "the harness built an invalid configuration");
  CheckingSink sink;
  core::Engine engine(cfg, sink);
  QF_FUZZ_CHECK(engine.configured(), "engine refused a valid configuration");

  fuzz::run_events(engine, sink, in, 1'000'000'000);
  return 0;
}
