#include "qfusion/core/nav1d.hpp"

namespace qfusion::core {

void Nav1D::reset(double v0, double p0) {
  started_ = false;
  t_ = 0;
  a_ = 0.0;
  v_ = v0;
  p_ = p0;
}

}  // namespace qfusion::core
