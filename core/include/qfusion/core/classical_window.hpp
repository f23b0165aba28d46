// Classical prediction over an atom shot's window [t0, t0 + 2T].
//
// The interferometer phase is k_eff * integral g(tau) a(t0 + tau) dtau with the
// triangular sensitivity g(tau) = tau on [0, T] and 2T - tau on [T, 2T]
// (integral T^2). The classical samples are interpolated, linearly (on every
// piece both g and a are linear: Simpson's rule is exact) or, when they are
// dense, by cubic Lagrange interpolation over the four samples around each
// segment (g a is of degree 4 on a piece: 3-point Gauss-Legendre is exact);
// docs/method.md, "Classical prediction over the shot window", says which
// and why. The prediction is a weighted sum of samples; the sum of squared
// weights gives its white-noise variance factor.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "qfusion/hal/events.hpp"

namespace qfusion::core {

struct BufferedSample {
  hal::TimeNs t = 0;
  double accel = 0.0;
  bool valid = true;  // false: saturated or substituted by a hold
  // The smoother's forward filter after this sample (window_smoother.hpp):
  // the gains it ran with (their epoch), samples since it restarted,
  // acceleration, jerk, and the running sum of its normalised squared
  // innovations.
  std::uint16_t fwd_epoch = 0;
  std::uint32_t fwd_n = 0;
  double fwd_a = 0.0;
  double fwd_j = 0.0;
  double fwd_nis = 0.0;
};

// How the samples are interpolated across the window.
enum class WindowOrder : std::uint8_t {
  Linear,  // two samples per segment: exact for linear a(t)
  Cubic,   // four samples per segment: exact for cubic a(t)
};

struct WindowPrediction {
  bool ok = false;
  // Not ok because the window's first samples have already left a full ring
  // (a readout later than the ring holds: ClassicalRing::kCapacity).
  bool evicted = false;
  double accel = 0.0;          // sensitivity-weighted classical acceleration
  double weight_sq_sum = 0.0;  // sum of squared sample weights (noise factor)
  WindowOrder order = WindowOrder::Linear;
  // Ring indices of the samples that bracket the window (the last one at or
  // before its start, the first one at or after its end); the cubic order
  // also uses one more on each side (first - 1, last + 1).
  std::size_t first = 0, last = 0;
  // The lever from the signal's derivative to the interpolation error
  // (prior_error.hpp), with [ta, tb] the segment at t and t_j its stencil:
  //   linear  (1/T^2) int g(tau) (t - ta)(tb - t) [s^2]; error -a''/2 times it;
  //   cubic   (1/T^2) int g(tau) prod_j (t - t_j) [s^4]; error a''''/24 times it.
  double interp_lever = 0.0;
};

// Fixed-capacity ring of the most recent classical samples (oldest dropped).
class ClassicalRing {
 public:
  // A shot's window must still be here when the shot is resolved, which is
  // when its readout is in and the samples reach past the window. At the
  // highest rate the engine is built for (4 kHz) the worst case the default
  // timing accepts is a readout at the default readout_timeout_s (0.5 s; the
  // simulated latency is ~20 ms) after the trigger, with the window moved
  // later by the largest group delay (0.1 s), plus the window (2 ms), the
  // lookahead (3.5 periods) and the stencil's sample before it:
  //   (0.5 + 0.1 + 0.002) s * 4000 /s + 3.5 + 2 = 2414 samples,
  // rounded up to a power of two: 4096 = 1.02 s at 4 kHz (50x the simulated
  // latency), 4.1 s at 1 kHz, 20.5 s at 200 Hz. A readout later than that
  // finds its window gone: the shot is RejectedNoClassical and counted in
  // shots_window_evicted. 48 bytes a sample: 192 KiB.
  static constexpr std::size_t kCapacity = 4096;

  void clear() { head_ = 0; size_ = 0; }
  void push(const BufferedSample& s) {
    buf_[head_] = s;
    head_ = (head_ + 1) % kCapacity;
    if (size_ < kCapacity) ++size_;
  }
  // The slot of a new newest sample, for the caller to fill in place (the
  // per-sample path writes each field once instead of building and copying).
  BufferedSample& push_slot() {
    BufferedSample& s = buf_[head_];
    head_ = (head_ + 1) % kCapacity;
    if (size_ < kCapacity) ++size_;
    return s;
  }
  std::size_t size() const { return size_; }
  // i = 0 is the oldest retained sample.
  const BufferedSample& at(std::size_t i) const {
    return buf_[(head_ + kCapacity - size_ + i) % kCapacity];
  }
  const BufferedSample& newest() const { return at(size_ - 1); }

  // Index of the last sample with t <= time, or -1 if none. The samples
  // must be in strictly increasing time (the engine keeps them so).
  std::ptrdiff_t last_at_or_before(hal::TimeNs time) const;

  // Sensitivity-weighted prediction over [t0, t0 + 2T] (t0 on the samples'
  // time base). Fails when the window is not bracketed by samples (for the
  // cubic order: with one more on each side), a gap between the samples in
  // use exceeds max_gap_ns, or a sample in use is invalid.
  WindowPrediction predict_window(hal::TimeNs t0, hal::TimeNs two_T_ns, hal::TimeNs max_gap_ns,
                                  WindowOrder order = WindowOrder::Linear) const;

  // The sample nearest to time (the paper's raw a_c).
  WindowPrediction nearest(hal::TimeNs time, hal::TimeNs max_gap_ns) const;

 private:
  WindowPrediction predict_linear(hal::TimeNs t0, hal::TimeNs two_T_ns, hal::TimeNs max_gap_ns) const;
  WindowPrediction predict_cubic(hal::TimeNs t0, hal::TimeNs two_T_ns, hal::TimeNs max_gap_ns) const;
  // The window's start has left the ring: full, and its oldest sample is
  // after time.
  bool evicted_before(hal::TimeNs time) const { return size_ == kCapacity && at(0).t > time; }

  std::array<BufferedSample, kCapacity> buf_{};
  std::size_t head_ = 0;  // next write position
  std::size_t size_ = 0;
};

}  // namespace qfusion::core
