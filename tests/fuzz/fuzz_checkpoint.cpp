// Fuzz target: engine checkpoints (core/checkpoint.hpp) and the engine
// restored from them.
//
// Input: byte 0 = mode: bit 0 reseal (write this version's header and a
// correct CRC-32 over the next kCheckpointSize bytes, so the fuzzer reaches
// the value checks); bit 1 adopt identity (write the identity of the chosen
// configuration and its hash, so the checkpoint is compatible); bits 2-6
// the configuration (fuzz_engine's selector); bit 7 resume (a new time base
// after an outage of 1 h) instead of restore (same time base).
// Without reseal the rest is the checkpoint, any length; with it, the
// checkpoint is followed by events in fuzz_engine's encoding, fed to the
// restored engine from the snapshot's engine time.
//
// Checked: decode_checkpoint never crashes and names every refusal; an
// accepted checkpoint re-encodes to the same bytes; a compatible one is
// restored; from then on every fuzz_engine invariant holds (finite outputs,
// a positive semi-definite covariance, counters that add up), starting with
// the restored state itself.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "engine_checks.hpp"
#include "qfusion/core/checkpoint.hpp"

using namespace qfusion;

namespace {

// Byte offsets of the identity and its hash in the format (checkpoint.hpp:
// 16-byte header, then wall, engine t, sequence = 24 bytes).
constexpr std::size_t kIdentityAt = core::kCheckpointHeader + 24;
constexpr std::size_t kIdentityEnd = kIdentityAt + 4 + 8 + 8 + 8;

void put_le32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::uint8_t mode = data[0];
  const core::EngineConfig cfg = fuzz::make_config(static_cast<std::uint8_t>((mode >> 2) & 0x1Fu));
  const std::uint8_t* rest = data + 1;
  const std::size_t n = size - 1;

  std::vector<std::uint8_t> buf;
  std::size_t events_at = n;
  if (mode & 0x01u) {
    // A valid checkpoint of this configuration supplies the header (and the
    // identity bytes when adopting it).
    core::EngineSnapshot ref;
    ref.identity = core::identity_of(cfg);
    ref.config_hash = core::identity_hash(ref.identity);
    std::uint8_t good[core::kCheckpointSize];
    QF_FUZZ_CHECK(core::encode_checkpoint(ref, good, sizeof good), "encode_checkpoint failed");
    buf.assign(good, good + core::kCheckpointSize);
    events_at = n < core::kCheckpointPayload ? n : core::kCheckpointPayload;
    std::memcpy(buf.data() + core::kCheckpointHeader, rest, events_at);
    if (mode & 0x02u) std::memcpy(buf.data() + kIdentityAt, good + kIdentityAt, kIdentityEnd - kIdentityAt);
    put_le32(buf.data() + core::kCheckpointSize - 4, core::crc32(buf.data(), core::kCheckpointSize - 4));
  } else {
    buf.assign(rest, rest + n);
  }

  core::EngineSnapshot s;
  const core::CheckpointStatus st = core::decode_checkpoint(buf.data(), buf.size(), s);
  QF_FUZZ_CHECK(core::to_string(st)[0] != '\0' && core::to_string(st)[0] != '?', "unnamed checkpoint status");
  if (st != core::CheckpointStatus::Ok) return 0;

  QF_FUZZ_CHECK(buf.size() == core::kCheckpointSize, "accepted a checkpoint of the wrong size");
  std::uint8_t again[core::kCheckpointSize];
  QF_FUZZ_CHECK(core::encode_checkpoint(s, again, sizeof again), "re-encoding failed");
  QF_FUZZ_CHECK(std::memcmp(again, buf.data(), sizeof again) == 0, "encode(decode(x)) != x");

  const core::CheckpointCompat compat = core::check_compatible(s, cfg);
  if (mode & 0x02u) QF_FUZZ_CHECK(compat.ok, "the adopted identity is not compatible");
  if (!compat.ok) {
    QF_FUZZ_CHECK(compat.field[0] != '\0', "incompatible without naming the field");
    return 0;
  }

  fuzz::CheckingSink sink;
  core::Engine engine(cfg, sink);
  const bool resumed = (mode & 0x80u) ? engine.resume(s, 3600.0) : engine.restore(s);
  QF_FUZZ_CHECK(resumed, "a compatible checkpoint was refused");
  core::BiasFilter::Mat last_P = core::BiasFilter::Mat::Constant(-1.0);
  fuzz::check_engine(engine, sink, true, last_P);

  fuzz::Bytes in(rest + events_at, n - events_at);
  fuzz::run_events(engine, sink, in, (mode & 0x80u) ? 1'000'000'000 : s.engine_t_ns);
  return 0;
}
