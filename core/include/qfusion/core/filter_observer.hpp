// An optional observer of the bias filter's steps (bias_filter.hpp), for
// offline tools that need the whole filter history, e.g. a smoother over a
// recorded session. The filter calls it through a pointer when one is set:
// no allocation, and not a single number of the filter changes.
#pragma once

#include <cstdint>

#include <Eigen/Core>

#include "qfusion/core/filter_state.hpp"

namespace qfusion::core {

struct FilterStep {
  using Vec = Eigen::Matrix<double, state::kCount, 1>;
  using Mat = Eigen::Matrix<double, state::kCount, state::kCount>;
  using RowVec = Eigen::Matrix<double, 1, state::kCount>;

  enum class Kind : std::uint8_t { Predict, Update, Reinflate };
  Kind kind = Kind::Predict;
  // Engine time of the step [ns]: the shot window's midpoint for Predict (the
  // time predicted to) and Update, the re-acquisition's time for Reinflate.
  std::int64_t t_ns = 0;
  double dt_s = 0.0;     // Predict: the interval
  double shift = 0.0;    // Reinflate: the constant-bias shift asked for
  double z = 0.0;        // Update: measurement, H, variance, innovation gate's verdict
  RowVec H = RowVec::Zero();
  double r = 0.0;
  bool applied = false;  // Update: false when the gate refused it (x, P unchanged)
  Vec x_before = Vec::Zero();
  Mat P_before = Mat::Zero();
  Vec x_after = Vec::Zero();
  Mat P_after = Mat::Zero();
};

class FilterObserver {
 public:
  virtual ~FilterObserver() = default;
  virtual void on_filter_step(const FilterStep& step) = 0;
};

}  // namespace qfusion::core
