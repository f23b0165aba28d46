// Named indices of the bias filter's state x = [b_c, b_gm, s] (bias_filter.hpp)
// and of its 3x3 covariance P, also as stored row-major in a checkpoint.
#pragma once

namespace qfusion::core::state {

// Unscoped on purpose: the names index Eigen vectors and matrices directly.
enum Index : int {
  kConstBias = 0,  // b_c, random-constant bias [m/s^2]
  kGmBias = 1,     // b_gm, first-order Gauss-Markov bias [m/s^2]; b = b_c + b_gm (eq 3.6)
  kScale = 2,      // s, scale-factor error (a_c = (1 + s) a + b_c + b_gm + w)
};
inline constexpr int kCount = 3;

// Position of P(row, col) in a row-major array of kCount * kCount.
constexpr int flat(int row, int col) { return row * kCount + col; }

}  // namespace qfusion::core::state
