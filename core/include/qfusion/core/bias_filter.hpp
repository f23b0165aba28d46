// Error-state Kalman filter for the classical accelerometer's errors.
//
// State x = [b_c, b_gm, s] (filter_state.hpp: state::kConstBias, kGmBias,
// kScale): random-constant bias and first-order Gauss-Markov bias (tau, sigma),
// whose sum is the bias b of paper eq 3.6, and an optional scale-factor error.
// The classical model is
//   a_c = (1 + s) a + b_c + b_gm + w,
// so the measurement z = a_c - a_q has H = [1, 1, a_q]. Prediction uses the
// exact discretisation of the continuous model; the update is Joseph form with
// an innovation gate; after every step P is symmetrised and its diagonal kept
// non-negative. Fixed-size Eigen types only: nothing allocates.
#pragma once

#include <Eigen/Core>

#include "qfusion/core/config.hpp"
#include "qfusion/core/filter_observer.hpp"
#include "qfusion/core/filter_state.hpp"

namespace qfusion::core {

class BiasFilter {
 public:
  // Indexed by state::Index (filter_state.hpp).
  using Vec = Eigen::Matrix<double, state::kCount, 1>;
  using Mat = Eigen::Matrix<double, state::kCount, state::kCount>;
  using RowVec = Eigen::Matrix<double, 1, state::kCount>;

  struct Update {
    bool applied = false;     // false: rejected by the innovation gate
    double innovation = 0.0;  // z - H x
    double innovation_var = 0.0;
  };

  BiasFilter() = default;
  explicit BiasFilter(const FilterConfig& cfg);

  void reset();
  // t_ns: the engine time the step belongs to, only passed to the observer.
  void predict(double dt_s, std::int64_t t_ns = 0);
  // Fringe re-acquisition: adds the initial constant-bias variance (and the
  // initial scale-factor variance when it is estimated) to P; P stays PSD.
  // shift: added to the constant bias first (a detected offset).
  void reinflate(double shift = 0.0, std::int64_t t_ns = 0);
  // gate_sigma <= 0 disables the innovation gate.
  Update update(double z, double a_ref, double r, double gate_sigma, std::int64_t t_ns = 0);

  double bias() const { return x_(state::kConstBias) + x_(state::kGmBias); }
  double scale_factor() const { return x_(state::kScale); }
  double bias_variance() const;                      // var(b_c + b_gm)
  double measurement_prediction_variance(double a) const;  // H P H^T
  // Rate at which the bias variance grows between updates [(m/s^2)^2 / s].
  double bias_variance_rate() const;

  const Vec& state() const { return x_; }
  const Mat& covariance() const { return P_; }
  void set_state(const Vec& x, const Mat& P) { x_ = x; P_ = P; }
  // Every later predict, update and re-inflation is reported to it (nullptr: none).
  void set_observer(FilterObserver* observer) { observer_ = observer; }

 private:
  void condition();
  void notify(FilterStep& step) const;

  FilterObserver* observer_ = nullptr;
  FilterConfig cfg_{};
  Vec x_ = Vec::Zero();
  Mat P_ = Mat::Zero();
};

}  // namespace qfusion::core
