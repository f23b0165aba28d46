// Deterministic synthetic HAL event streams for engine tests.
//
// Independent of sim/: a truth acceleration, a classical sensor with bias,
// Gauss-Markov bias, scale factor and white noise, an interferometer (one or
// two channels) with acceleration-equivalent shot noise, and injected faults
// whose counts are reported so tests can check the engine's counters exactly.
// Uses std:: maths (not core's dmath): the streams only need to be
// reproducible on one platform, which a fixed seed gives.
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

#include "qfusion/hal/events.hpp"
#include "qfusion/hal/interfaces.hpp"

namespace qfusion::testsupport {

struct FaultRates {
  // Per classical sample (never two faulty samples in a row, and never near a
  // shot window, see GenConfig::fault_guard_samples).
  double classical_nonfinite = 0.0;  // accel NaN or +-inf (alternating)
  double classical_range = 0.0;      // |accel| = GenConfig::range_fault_value
  double classical_backwards = 0.0;  // sample stamped 1 ms before the previous one
  double classical_saturated = 0.0;  // classical_status::kSaturated set
  double classical_seq_skip = 0.0;   // sample counter jumps by one extra
  // Per shot; at most one of these per shot (cumulative probabilities <= 1).
  double trigger_glitch = 0.0;       // a second edge 50 ms after the trigger (no readout)
  double trigger_backwards = 0.0;    // an extra edge stamped 300 ms in the past
  double readout_missing = 0.0;      // no readout at all
  double readout_late = 0.0;         // readout arrives at t + late_delay_s
  double readout_duplicate = 0.0;    // channel 0 readout sent twice (1 ms apart)
  double readout_no_trigger = 0.0;   // an extra readout with a seq never triggered
  double readout_bad_channel = 0.0;  // an extra readout on a channel that does not exist
  double readout_bad_signal = 0.0;   // channel 0 signal NaN or 1.7 (alternating)
};

struct GenConfig {
  std::uint64_t seed = 1;
  double duration_s = 60.0;
  hal::TimeNs t_start_ns = 1'000'000'000;
  std::uint32_t classical_seq0 = 100;
  std::uint32_t shot_seq0 = 7;
  double classical_rate_hz = 200.0;
  double shot_period_s = 1.0;
  double first_shot_s = 0.5015;     // first trigger, after t_start (1.5 ms after a sample)
  double readout_latency_s = 0.05;  // t_rx = t + 2T + latency (+ 1 ms per channel index)
  double late_delay_s = 0.7;        // t_rx of a late readout, after its trigger
  double tail_s = 1.0;              // no trigger within this of the end

  // Interferometer.
  double wavelength_m = 780e-9;
  double half_T_s = 1e-3;
  int channels = 1;
  double phi0[2] = {0.0, 1.5707963267948966};
  double contrast = 1.0;
  double offset = 0.0;
  double atoms = 1e4;
  double quantum_accel_sigma = 0.0;  // white acceleration-equivalent noise per shot and channel

  // Truth: a(t) = a0 + ramp (t - t_start) + amp sin(2 pi freq (t - t_start)).
  double a0 = 0.0;
  double ramp = 0.0;
  double amp = 0.0;
  double freq_hz = 0.05;

  // Classical sensor: a_c = (1 + scale_factor) a + bias_const + b_gm(t) + w.
  double bias_const = 0.0;
  double gm_sigma = 0.0;
  double gm_tau_s = 2000.0;
  double scale_factor = 0.0;
  double classical_sigma = 0.0;

  double range_fault_value = 5000.0;
  int fault_guard_samples = 3;
  FaultRates faults{};
};

struct ShotTruth {
  std::uint32_t seq = 0;
  hal::TimeNs t = 0;
  double a_window = 0.0;   // sensitivity-weighted true acceleration over [t, t + 2T]
  double bias = 0.0;       // total classical bias (b_c + b_gm) at the shot
  double signal[2] = {0.0, 0.0};
  double a_shot[2] = {0.0, 0.0};  // a_window plus the channel's shot noise
  bool readout_sent = false;      // an in-time readout was sent for every channel
  bool missing = false;
  bool late = false;
  bool bad_signal = false;
  bool duplicate = false;
};

struct InjectedCounts {
  std::uint64_t classical_events = 0;
  std::uint64_t classical_nonfinite = 0;
  std::uint64_t classical_range = 0;
  std::uint64_t classical_backwards = 0;
  std::uint64_t classical_saturated = 0;
  std::uint64_t classical_seq_skips = 0;

  std::uint64_t trigger_events = 0;
  std::uint64_t triggers_normal = 0;
  std::uint64_t trigger_glitches = 0;
  std::uint64_t trigger_backwards = 0;

  std::uint64_t readout_events = 0;
  std::uint64_t readouts_in_time = 0;  // should all be matched (incl. bad signal)
  std::uint64_t readouts_late = 0;
  std::uint64_t readouts_duplicate = 0;
  std::uint64_t readouts_no_trigger = 0;
  std::uint64_t readouts_bad_channel = 0;

  std::uint64_t shots_missing = 0;
  std::uint64_t shots_late = 0;
  std::uint64_t shots_bad_signal = 0;
  std::uint64_t shots_good = 0;  // normal trigger with in-time, valid readouts
};

struct Generated {
  std::vector<hal::InputEvent> events;  // delivery order
  std::vector<ShotTruth> shots;         // one per normal trigger
  InjectedCounts injected;
  // Per nominal classical sample k.
  std::vector<hal::TimeNs> sample_t;
  std::vector<double> sample_truth;  // a(t_k)
  std::vector<double> sample_bias;   // b_c + b_gm(t_k)
  std::vector<bool> sample_faulty;   // a value/time fault was injected at k
};

// k_eff T^2 from the generator's own parameters (4 pi / lambda * T^2).
double gen_scale(const GenConfig& cfg);
double truth_accel(const GenConfig& cfg, hal::TimeNs t);
// (1/T^2) * integral over [t0, t0 + 2T] of the triangular sensitivity times a(t).
double truth_window(const GenConfig& cfg, hal::TimeNs t0);
Generated generate(const GenConfig& cfg);

// Nominal sample index at or before t.
std::int64_t sample_index(const GenConfig& cfg, hal::TimeNs t);

// Event constructors and the event's delivery-relevant time.
hal::InputEvent ev_classical(hal::TimeNs t, double accel, std::uint32_t seq, std::uint8_t status = 0);
hal::InputEvent ev_trigger(hal::TimeNs t, std::uint32_t seq);
hal::InputEvent ev_readout(hal::TimeNs t_rx, std::uint32_t seq, std::uint8_t channel, double signal,
                           double atoms);
using hal::event_time;

inline constexpr hal::TimeNs kNsPerS = 1'000'000'000;
inline hal::TimeNs to_ns(double s) { return static_cast<hal::TimeNs>(s * 1e9 + (s >= 0 ? 0.5 : -0.5)); }

}  // namespace qfusion::testsupport
