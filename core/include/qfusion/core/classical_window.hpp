// Classical prediction over an atom shot's window [t0, t0 + 2T].
//
// The interferometer phase is k_eff * integral g(tau) a(t0 + tau) dtau with the
// triangular sensitivity g(tau) = tau on [0, T] and 2T - tau on [T, 2T]
// (integral T^2). The classical samples are linearly interpolated, so on every
// piece both g and a are linear and Simpson's rule integrates them exactly.
// The prediction is a weighted sum of samples; the sum of squared weights
// gives its white-noise variance factor.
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
};

struct WindowPrediction {
  bool ok = false;
  double accel = 0.0;          // sensitivity-weighted classical acceleration
  double weight_sq_sum = 0.0;  // sum of squared sample weights (noise factor)
  // Ring indices of the first and last sample the prediction uses.
  std::size_t first = 0, last = 0;
  // (1/T^2) integral of g(tau) (t - ta)(tb - t) over the window [s^2], [ta, tb]
  // the interpolation segment at t: the lever from a'' to the interpolation
  // error, -a''/2 times this (prior_error.hpp).
  double interp_lever = 0.0;
};

// Fixed-capacity ring of the most recent classical samples (oldest dropped).
class ClassicalRing {
 public:
  static constexpr std::size_t kCapacity = 1024;  // 5.1 s at 200 Hz

  void clear() { head_ = 0; size_ = 0; }
  void push(const BufferedSample& s) {
    buf_[head_] = s;
    head_ = (head_ + 1) % kCapacity;
    if (size_ < kCapacity) ++size_;
  }
  std::size_t size() const { return size_; }
  // i = 0 is the oldest retained sample.
  const BufferedSample& at(std::size_t i) const {
    return buf_[(head_ + kCapacity - size_ + i) % kCapacity];
  }
  const BufferedSample& newest() const { return at(size_ - 1); }

  // Index of the last sample with t <= time, or -1 if none.
  std::ptrdiff_t last_at_or_before(hal::TimeNs time) const;

  // Sensitivity-weighted prediction over [t0, t0 + 2T]. Fails when the window
  // is not bracketed by samples, a bracketing gap exceeds max_gap_ns, or a
  // sample in use is invalid.
  WindowPrediction predict_window(hal::TimeNs t0, hal::TimeNs two_T_ns,
                                  hal::TimeNs max_gap_ns) const;

  // The sample nearest to time (the paper's raw a_c).
  WindowPrediction nearest(hal::TimeNs time, hal::TimeNs max_gap_ns) const;

 private:
  std::array<BufferedSample, kCapacity> buf_{};
  std::size_t head_ = 0;  // next write position
  std::size_t size_ = 0;
};

}  // namespace qfusion::core
