// Engine checkpoints: the state a restart needs to resume without relearning,
// as a fixed-size POD, and its serialisation to a fixed byte buffer.
//
// The byte format (little-endian, independent of the host ABI):
//   0   8  magic "QFCKPT\r\n"  (the CR LF catches text-mode mangling)
//   8   4  format version (kCheckpointVersion)
//   12  4  payload size in bytes (kCheckpointPayload)
//   16  .. payload: the EngineSnapshot fields in declaration order, each as
//          its exact bit pattern (doubles as IEEE-754 binary64)
//   end 4  CRC-32 (IEEE 802.3, reflected, as zlib) over every byte before it
// Decoding checks, in order: the length, the magic, the version, the size,
// the CRC, then the values (finite numbers, symmetric positive semi-definite
// covariances, flags 0 or 1, magnitudes an engine can reach). A file of
// another version (an older one included) is BadVersion: there is no
// conversion, the daemon moves it aside and starts fresh. Nothing here
// allocates or does I/O; the file side is platform/linux (checkpoint_file.hpp).
#pragma once

#include <cstddef>
#include <cstdint>

#include "qfusion/core/config.hpp"

namespace qfusion::core {

// 2: the online fringe estimate (fringe_tracker.hpp), the stamp-jitter
// estimators (prior_error.hpp), engine.fringe.estimate in the identity.
// 3: the window smoother's q, forward filter and dynamics estimate
// (window_smoother.hpp, dynamics_estimate.hpp), the shots' phase spread
// (phase_diversity.hpp), the output's blended bias (filter.output_bias_tau_s).
inline constexpr std::uint32_t kCheckpointVersion = 3;

// What identifies a compatible configuration: the fields that change the
// meaning of the filter state (the bias is in the classical sensor's units
// for this mode, the scale factor exists or not, the fringe index counts
// fringes of this k_eff T^2 and this channel layout, the fringe estimate
// exists or not).
struct CheckpointIdentity {
  std::uint8_t mode = 0;                 // core::Mode
  std::uint8_t estimate_scale_factor = 0;
  std::uint8_t estimate_fringe = 0;      // qfusion mode with fringe.estimate: the engine tracks it
  std::uint8_t channels = 0;
  double half_interrogation_s = 0.0;
  double wavelength_m = 0.0;
};

// One channel's online fringe estimate (fringe_tracker.hpp): the tracker's
// state x = [O, C, dO/dt, dC/dt] and P (row-major 4x4), its time base, and
// the estimate the model and resolver use, which is the tracker's state as
// of its last applied update (a refused shot predicts the tracker on).
struct FringeSnapshot {
  double x[4] = {};
  double P[16] = {};
  std::uint8_t started = 0;
  std::uint8_t outlier_run = 0;          // refusals in a row (< FringeTracker::kReinflateAfter)
  double t_s = 0.0;                      // engine time of the last update [s]
  double offset = 0.0, contrast = 0.0;   // in use
  double var_offset = 0.0, var_contrast = 0.0, cov = 0.0;
};

// A stamp-jitter estimator (prior_error.hpp): intervals seen, their mean
// and variance.
struct JitterSnapshot {
  std::int32_t n = 0;
  double mean_s = 0.0;
  double var_s2 = 0.0;
  std::uint8_t skip_next = 0;  // the next interval starts at an odd event
};

// The window smoother (window_smoother.hpp): the q it runs with, its
// forward filter after the newest sample and the dynamics estimate
// (dynamics_estimate.hpp). All zero when the smoother is off.
struct SmootherSnapshot {
  double q = 0.0;
  std::uint8_t fwd_have = 0;
  std::int64_t fwd_t_ns = 0;
  std::uint32_t fwd_n = 0;
  double fwd_a = 0.0, fwd_j = 0.0, fwd_nis = 0.0;
  std::int32_t dyn_blocks = 0;
  double dyn_q = 0.0;
  std::uint32_t dyn_count = 0;
  double dyn_sum = 0.0;
  std::uint8_t dyn_means = 0;
  double dyn_m0 = 0.0, dyn_m1 = 0.0;
  std::uint8_t dyn_have_t = 0;
  std::int64_t dyn_last_t_ns = 0;
};

struct EngineSnapshot {
  // Filled by the platform: CLOCK_REALTIME ns when the snapshot was taken
  // (the only clock that means something across a restart or reboot).
  std::int64_t wall_ns = 0;
  // Engine time (the backend's CLOCK_MONOTONIC) of the newest input seen.
  std::int64_t engine_t_ns = 0;
  std::uint64_t sequence = 0;            // snapshot number within a run (platform)

  CheckpointIdentity identity{};
  std::uint64_t config_hash = 0;         // identity_hash(identity), shown by tools

  // Bias filter: x = [b_c, b_gm, s] indexed by state::Index, P row-major:
  // P(i, j) at P[state::flat(i, j)] (filter_state.hpp).
  double x[3] = {};
  double P[9] = {};
  std::uint8_t filter_started = 0;
  std::int64_t filter_t_ns = 0;          // filter time base (engine time)

  // Fringe tracking.
  std::uint8_t have_accepted_shot = 0;
  std::int64_t last_accepted_t_ns = 0;
  std::int32_t last_fringe = 0;
  std::uint64_t shots_accepted = 0;      // accepted shots behind these estimates

  // Online fringe offset and contrast, per channel (all zero when the
  // identity has no fringe estimate; channels beyond identity.channels too).
  FringeSnapshot fringe[kMaxChannels] = {};
  // The recent shots' phase spread that gates the fringe estimate
  // (phase_diversity.hpp): shots averaged, mean cos and sin.
  std::int32_t phase_n = 0;
  double phase_cos = 0.0;
  double phase_sin = 0.0;

  // Stamp jitter of the classical and trigger streams (restored on the same
  // time base only).
  JitterSnapshot classical_jitter{};
  JitterSnapshot trigger_jitter{};
  // The window smoother: its q and estimate always, its stream state on
  // the same time base only.
  SmootherSnapshot smoother{};
  // The output's blended bias (engine_output.cpp), on the same time base
  // only: running, its value, the sample it was last moved at.
  std::uint8_t blend_have = 0;
  double blend_bias = 0.0;
  std::int64_t blend_t_ns = 0;

  // Stream continuity (used only when resuming on the same time base).
  std::uint8_t have_classical = 0;
  std::int64_t last_classical_t_ns = 0;
  std::uint32_t last_classical_seq = 0;
  double last_classical_accel = 0.0;
  std::uint8_t have_trigger = 0;
  std::int64_t last_trigger_t_ns = 0;
  std::uint8_t pending_shots = 0;        // shots open when taken (not carried)

  // 1D navigation.
  std::uint8_t nav_started = 0;
  std::int64_t nav_t_ns = 0;
  double nav_a = 0.0;
  double nav_v = 0.0;
  double nav_p = 0.0;
};

inline constexpr std::size_t kCheckpointHeader = 16;
inline constexpr std::size_t kFringeSnapshotBytes = 20 * 8 + 1 + 1 + 8 + 5 * 8;  // x, P, time, in use
inline constexpr std::size_t kJitterSnapshotBytes = 4 + 8 + 8 + 1;
inline constexpr std::size_t kPhaseSnapshotBytes = 4 + 8 + 8;
inline constexpr std::size_t kBlendSnapshotBytes = 1 + 8 + 8;
inline constexpr std::size_t kSmootherSnapshotBytes = 8 + 1 + 8 + 4 + 3 * 8 + 4 + 8 + 4 + 8 + 1 + 2 * 8 + 1 + 8;
inline constexpr std::size_t kCheckpointPayload =
    8 + 8 + 8 +                                                     // wall, engine t, sequence
    4 + 8 + 8 + 8 +                                                 // identity + hash
    12 * 8 + 1 + 8 +                                                // x, P, filter time
    1 + 8 + 4 + 8 +                                                 // fringe tracking
    static_cast<std::size_t>(kMaxChannels) * kFringeSnapshotBytes +  // fringe estimate
    kPhaseSnapshotBytes +                                           // phase spread
    2 * kJitterSnapshotBytes +                                      // stamp jitter
    kSmootherSnapshotBytes +                                        // window smoother
    kBlendSnapshotBytes +                                           // output blend
    1 + 8 + 4 + 8 + 1 + 8 + 1 +                                     // streams
    1 + 8 + 8 + 8 + 8;                                              // nav
inline constexpr std::size_t kCheckpointSize = kCheckpointHeader + kCheckpointPayload + 4;

enum class CheckpointStatus : std::uint8_t {
  Ok,
  Truncated,    // fewer bytes than a checkpoint
  TooLong,      // more bytes than a checkpoint (trailing garbage)
  BadMagic,     // not a qfusion checkpoint
  BadVersion,   // written by another format version
  BadSize,      // the header's payload size is not this version's
  BadCrc,       // the bytes were damaged
  BadValue,     // CRC fine but a value is impossible (NaN, negative variance...)
};

const char* to_string(CheckpointStatus s);

// FNV-1a 64 over the identity fields' bit patterns.
std::uint64_t identity_hash(const CheckpointIdentity& id);
CheckpointIdentity identity_of(const EngineConfig& cfg);

// CRC-32 (IEEE, reflected polynomial 0xEDB88320, init and final xor
// 0xFFFFFFFF): crc32("123456789") == 0xCBF43926.
std::uint32_t crc32(const std::uint8_t* data, std::size_t n);

// Writes exactly kCheckpointSize bytes; returns false if cap is too small.
bool encode_checkpoint(const EngineSnapshot& s, std::uint8_t* out, std::size_t cap);
// Decodes n bytes; out is written only when the result is Ok.
CheckpointStatus decode_checkpoint(const std::uint8_t* in, std::size_t n, EngineSnapshot& out);

// Compatibility of a checkpoint with a configuration. field names the first
// identity field that differs ("" when compatible), with both values.
struct CheckpointCompat {
  bool ok = true;
  const char* field = "";  // e.g. "engine.atom.half_interrogation_s"
  double checkpoint_value = 0.0;
  double config_value = 0.0;
};
CheckpointCompat check_compatible(const EngineSnapshot& s, const EngineConfig& cfg);

}  // namespace qfusion::core
