// Events that cross the hardware abstraction boundary.
//
// All times are CLOCK_MONOTONIC nanoseconds (int64) so events from different
// devices compare directly. Every record is a trivially copyable POD: it can be
// logged, replayed and sent through a lock-free queue without allocation.
#pragma once

#include <cstdint>
#include <type_traits>

namespace qfusion::hal {

using TimeNs = std::int64_t;

// Where a timestamp came from (the Linux backend maps CLOCK_REALTIME socket
// stamps onto CLOCK_MONOTONIC and records that it did).
enum class TimeSource : std::uint8_t {
  Simulated = 0,  // virtual clock of the simulated backend
  Hardware = 1,   // controller or device hardware stamp, mapped to monotonic
  Kernel = 2,     // kernel receive stamp (SO_TIMESTAMPING software / GPIO edge)
  User = 3,       // read in user space after the fact (least accurate)
};

// Status bits reported by the classical sensor itself.
namespace classical_status {
inline constexpr std::uint8_t kSaturated = 1u << 0;   // sensor clipped
inline constexpr std::uint8_t kSelfTestFail = 1u << 1;
inline constexpr std::uint8_t kOverTemp = 1u << 2;
}  // namespace classical_status

// One classical accelerometer reading (specific force along the sensitive axis).
struct ClassicalSample {
  TimeNs t = 0;
  double accel = 0.0;       // m/s^2
  std::uint32_t seq = 0;    // sensor sample counter
  std::uint8_t status = 0;  // classical_status bits
  TimeSource time_source = TimeSource::Simulated;
};

// GPIO edge marking the first beam-splitter pulse of an interferometer cycle.
// The atoms sense acceleration over [t, t + 2T].
struct ShotTrigger {
  TimeNs t = 0;
  std::uint32_t seq = 0;  // cycle counter (the readout repeats it)
  TimeSource time_source = TimeSource::Simulated;
};

// Detection result of one interferometer, arriving some time after the shot.
struct ShotReadout {
  TimeNs t_rx = 0;           // when the readout arrived
  std::uint32_t seq = 0;     // cycle counter of the trigger it belongs to
  std::uint8_t channel = 0;  // interferometer index (0, or 0/1 for a quadrature pair)
  double signal = 0.0;       // normalised fringe signal S/N, nominally in [-1, 1]
  double atoms = 0.0;        // detected atom number N
};

// Flags on every fused output (a health summary, cheap to test).
namespace fused_flags {
inline constexpr std::uint16_t kBiasConverged = 1u << 0;    // bias sigma below threshold
inline constexpr std::uint16_t kNoQuantumAiding = 1u << 1;  // no accepted shot recently
inline constexpr std::uint16_t kClassicalSaturated = 1u << 2;
inline constexpr std::uint16_t kClassicalGap = 1u << 3;     // samples missing before this one
inline constexpr std::uint16_t kHeld = 1u << 4;             // input rejected, previous value held
inline constexpr std::uint16_t kScaleFactorEstimated = 1u << 5;
inline constexpr std::uint16_t kReacquiring = 1u << 6;      // fringe tracking re-initialised, no shot since
inline constexpr std::uint16_t kClassicalSuspect = 1u << 7; // spike, step or stuck reading detected
}  // namespace fused_flags

// One fused output per accepted classical sample.
struct FusedOutput {
  TimeNs t = 0;
  std::uint32_t seq = 0;       // seq of the classical sample it corrects
  double accel = 0.0;          // a_out = (a_c - b) / (1 + s)   [m/s^2]
  double accel_sigma = 0.0;    // 1-sigma of a_out from the filter and sensor noise
  double bias = 0.0;           // current total classical bias estimate [m/s^2]
  double scale_factor = 0.0;   // current scale-factor error estimate [-]
  double velocity = 0.0;       // m/s, trapezoidal integral of accel
  double position = 0.0;       // m, trapezoidal integral of velocity
  std::int32_t fringe = 0;     // fringe number n of the last accepted shot
  std::uint16_t flags = 0;     // fused_flags bits
};

// Why a shot was (not) used. Accepted is zero so "ok" tests are cheap.
enum class ShotDecision : std::uint8_t {
  Accepted = 0,
  RejectedAmbiguous,       // P(chosen fringe wrong) above the configured bound
  RejectedResidual,        // chosen candidate too far from the prior
  RejectedInnovation,      // Kalman innovation gate
  RejectedLowSlope,        // shot near a fringe peak: almost no information
  RejectedPriorTooWide,    // prior too uncertain for the candidate search
  RejectedBadReadout,      // non-finite or out-of-range signal / atom number
  RejectedNoClassical,     // no classical samples covering the shot window
  RejectedInconsistent,    // two interferometers disagree
  MissingReadout,          // trigger whose readout never came
  kCount
};

// Status record emitted once per shot (accepted or not).
struct ShotStatus {
  TimeNs t_trigger = 0;
  std::uint32_t seq = 0;
  ShotDecision decision = ShotDecision::Accepted;
  std::uint8_t channel_mask = 0;  // interferometers whose readout was used
  std::int8_t branch = 0;          // s = +1 / -1 of the chosen candidate (0 if none)
  std::int32_t fringe = 0;         // n of the chosen candidate
  double a_prior = 0.0;            // classical prediction over the shot window
  double a_prior_sigma = 0.0;
  double a_quantum = 0.0;          // unwrapped atom acceleration a_q
  double a_quantum_sigma = 0.0;
  double p_wrong = 0.0;            // probability that (s, n) is wrong
  double margin = 0.0;             // log-likelihood ratio best vs runner-up
  double innovation = 0.0;         // z - H x (0 when not updated)
  double bias = 0.0;               // bias estimate after this shot
  double bias_sigma = 0.0;
  double scale_factor = 0.0;
};

static_assert(std::is_trivially_copyable_v<ClassicalSample>);
static_assert(std::is_trivially_copyable_v<ShotTrigger>);
static_assert(std::is_trivially_copyable_v<ShotReadout>);
static_assert(std::is_trivially_copyable_v<FusedOutput>);
static_assert(std::is_trivially_copyable_v<ShotStatus>);

}  // namespace qfusion::hal
