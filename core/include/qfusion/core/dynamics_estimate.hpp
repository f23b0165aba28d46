// The platform dynamics as the window smoother models them
// (window_smoother.hpp): the spectral density q of the jerk's random walk,
// learnt from the classical stream itself. The stream is cut into blocks of
// tau (0.1 s); the second difference D = m2 - 2 m1 + m0 of three
// consecutive block means has, for that model and white noise sigma_c,
//   E[D^2] = (11/20) q tau^3 + 6 sigma_c^2 / L     (L samples a block:
// D = tau^2 times the quadratic B-spline of width 3 tau against a'', whose
// square integrates to 11/20 / tau), so at this lag, where the signal is
// ~1000x the white part for the paper's scenario,
//   q = (D^2 - 6 sigma_c^2 / L) / (0.55 tau^3),
// averaged over blocks (cumulative, then an EWMA). Per sample it is one
// addition; its whole state is a few numbers (checkpointed). Which q the
// smoother uses is smoother_q() below.
#pragma once

#include <cstdint>

#include "qfusion/core/classical_window.hpp"

namespace qfusion::core {

struct DynamicsState {
  std::int32_t blocks = 0;      // differences averaged (up to kWarmup)
  double q_hat = 0.0;
  std::uint32_t count = 0;      // samples in the open block
  double sum = 0.0;             // their sum
  std::uint8_t means = 0;       // complete block means held (0..2)
  double m0 = 0.0, m1 = 0.0;    // the older and the newer
  std::uint8_t have_t = 0;
  std::int64_t last_t_ns = 0;   // the last sample added
};

class DynamicsEstimate {
 public:
  static constexpr int kWarmup = 256;   // cumulative mean over the first blocks, then EWMA 1/256
  static constexpr int kMinBlocks = 64; // differences before the estimate is used (6.4 s; sd ~0.2)

  void configure(double rate_hz, double white_var, double lag_s, double max_gap_s);
  // Every classical sample; an invalid one or a gap starts the blocks again.
  void add(const BufferedSample& s);
  bool ready() const { return st_.blocks >= kMinBlocks; }
  double q() const { return st_.q_hat; }  // may be <= 0 for a still platform

  const DynamicsState& state() const { return st_; }
  void set_state(const DynamicsState& s) { st_ = s; }
  void restart_blocks();  // a new time base: the estimate stays, the blocks go

 private:
  void close_block();
  std::uint32_t block_ = 2;
  double white_var_ = 0.0;
  double tau_ = 0.0;
  std::int64_t max_gap_ns_ = 0;
  DynamicsState st_{};
};

// The q the smoother runs with: 1.25 times the estimate (a q too small makes
// the smoother's variance too small, one too large costs optimality, both
// only as q^(1/4)), at least floor_q, rounded up to a power of 2^(1/4) of
// floor_q so its gains change rarely; the current level is kept while it is
// within a factor 1.5 above what is needed (hysteresis).
double smoother_q(double estimate, double current, double floor_q);

// Per sample: defined here so the engine inlines it (a block's end is not).
inline void DynamicsEstimate::add(const BufferedSample& s) {
  const bool gap = st_.have_t != 0 && s.t - st_.last_t_ns > max_gap_ns_;
  st_.have_t = 1;
  st_.last_t_ns = s.t;
  if (!s.valid || gap) {
    restart_blocks();
    if (!s.valid) return;
    st_.have_t = 1;
    st_.last_t_ns = s.t;
  }
  st_.sum += s.accel;
  if (++st_.count < block_) return;
  close_block();
}

}  // namespace qfusion::core
