// The platform dynamics estimate (dynamics_estimate.hpp).
#include "qfusion/core/dynamics_estimate.hpp"

#include "qfusion/core/dmath.hpp"

namespace qfusion::core {
namespace {

constexpr int kMaxLevels = 320;  // 2^(1/4) steps: 2^80 above the floor
constexpr double kStep = 1.18920711500272106672;  // 2^(1/4)
constexpr double kSafety = 1.25;
constexpr double kHysteresis = 1.5;
constexpr double kSplineSquare = 0.55;  // integral of the cardinal quadratic B-spline squared

}  // namespace

void DynamicsEstimate::configure(double rate_hz, double white_var, double lag_s, double max_gap_s) {
  const double n = dm::round_half_away(lag_s * rate_hz);
  block_ = n < 2.0 ? 2u : static_cast<std::uint32_t>(n);
  tau_ = static_cast<double>(block_) / rate_hz;
  white_var_ = white_var;
  max_gap_ns_ = static_cast<std::int64_t>(dm::round_half_away(max_gap_s * 1e9));
  st_ = DynamicsState{};
}

void DynamicsEstimate::restart_blocks() {
  st_.count = 0;
  st_.sum = 0.0;
  st_.means = 0;
  st_.have_t = 0;
}

// A block is complete: its mean, and the second difference of the last three.
void DynamicsEstimate::close_block() {
  const double mean = st_.sum / static_cast<double>(block_);
  st_.count = 0;
  st_.sum = 0.0;
  if (st_.means == 2) {
    const double d = mean - 2.0 * st_.m1 + st_.m0;
    const double q_block = (d * d - 6.0 * white_var_ / static_cast<double>(block_)) /
                           (kSplineSquare * tau_ * tau_ * tau_);
    if (dm::is_finite(q_block)) {
      const double alpha = 1.0 / static_cast<double>(st_.blocks < kWarmup ? st_.blocks + 1 : kWarmup);
      st_.q_hat += alpha * (q_block - st_.q_hat);
      if (st_.blocks < kWarmup) ++st_.blocks;
    }
  } else {
    ++st_.means;
  }
  st_.m0 = st_.m1;
  st_.m1 = mean;
}

double smoother_q(double estimate, double current, double floor_q) {
  double need = kSafety * estimate;
  if (!(need > floor_q)) need = floor_q;
  if (current >= need && current <= kHysteresis * need) return current;
  double level = floor_q;
  for (int k = 0; k < kMaxLevels && level < need; ++k) level *= kStep;
  return level;
}

}  // namespace qfusion::core
