// The decimation filter of the fused output ([output] decimation = N): one
// fused frame per N engine outputs (one engine output per classical sample),
// carrying the mean of those N outputs -- a boxcar (CIC of order 1) FIR:
//   H(f) = sin(pi f N / fs) / (N sin(pi f / fs)),  fs = classical rate,
// unit gain at DC, first null at the output rate fs / N (everything that
// would alias onto DC is nulled), group delay (N - 1) / 2 input samples.
// Per block:
//   accel        mean of the N accels (a non-finite one makes it NaN, sent
//                as "not available")
//   accel_sigma  mean of the N sigmas: the sigma of the mean when the N
//                errors are fully correlated (the bias and scale-factor
//                estimate, which dominate, change only at shots), an upper
//                bound for any correlation (sd(sum) <= sum of sd)
//   flags        OR of the N flags (a held or saturated sample anywhere
//                in the block shows)
//   t, seq and the rest: the block's last output (the frame is sent then).
// Blocks count engine outputs from the start of the run. N = 1 passes every
// output through unchanged (bit-identical to no decimation). Shared by
// qfusiond (Pipeline) and qfusion-replay (ReplayDecimation), so a replay
// gives the live frames bit for bit. Allocation-free, deterministic (the
// sums restart each block, in the order the outputs come).
#pragma once

#include <cstdint>

#include "qfusion/hal/events.hpp"

namespace qfusion::pipeline {

class FusedDecimator {
 public:
  static constexpr std::uint32_t kMaxFactor = 1000;

  explicit FusedDecimator(std::uint32_t factor = 1) : n_(factor < 1 ? 1 : factor > kMaxFactor ? kMaxFactor : factor) {}

  // Adds one engine output; true when it completes a block, with the
  // block's output in out (out is untouched otherwise).
  bool push(const hal::FusedOutput& in, hal::FusedOutput& out) {
    if (n_ == 1) {
      out = in;
      return true;
    }
    sum_accel_ += in.accel;
    sum_sigma_ += in.accel_sigma;
    flags_ = static_cast<std::uint16_t>(flags_ | in.flags);
    if (++k_ < n_) return false;
    const double n = static_cast<double>(n_);
    out = in;
    out.accel = sum_accel_ / n;
    out.accel_sigma = sum_sigma_ / n;
    out.flags = flags_;
    reset();
    return true;
  }

  void reset() {
    k_ = 0;
    sum_accel_ = 0.0;
    sum_sigma_ = 0.0;
    flags_ = 0;
  }

  std::uint32_t factor() const { return n_; }
  std::uint32_t pending() const { return k_; }  // outputs in the current block

 private:
  std::uint32_t n_;
  std::uint32_t k_ = 0;
  double sum_accel_ = 0.0;
  double sum_sigma_ = 0.0;
  std::uint16_t flags_ = 0;
};

}  // namespace qfusion::pipeline
