#include "qfusion/smoother/session_recorder.hpp"

#include <cinttypes>
#include <cmath>

namespace qfusion::smoother {

SessionRecorder::SessionRecorder() = default;

SessionRecorder::~SessionRecorder() {
  if (samples_f_ != nullptr) std::fclose(samples_f_);
  if (steps_f_ != nullptr) std::fclose(steps_f_);
}

bool SessionRecorder::open(std::string& err, int n_extra) {
  n_extra_ = n_extra < 0 ? 0 : (n_extra > kMaxExtra ? kMaxExtra : n_extra);
  samples_f_ = std::tmpfile();
  steps_f_ = std::tmpfile();
  if (samples_f_ == nullptr || steps_f_ == nullptr) {
    err = "cannot create the smoother's temporary files";
    return false;
  }
  ok_ = true;
  return true;
}

void SessionRecorder::fail(const std::string& what) {
  if (ok_) error_ = what;
  ok_ = false;
}

void SessionRecorder::on_filter_step(const core::FilterStep& step) {
  if (!ok_) return;
  if (!have_initial_) {
    have_initial_ = true;
    x0_ = step.x_before;
    P0_ = step.P_before;
  }
  StepRecord r;
  r.t_ns = step.t_ns;
  if (step.kind == core::FilterStep::Kind::Predict) return;  // the smoother predicts itself
  if (step.kind == core::FilterStep::Kind::Update) {
    if (!step.applied) return;  // refused by the gate: no information
    r.kind = StepRecord::kUpdate;
    r.z = step.z;
    r.r = step.r;
    for (int i = 0; i < 3; ++i) r.H[i] = step.H(i);
    ++updates_;
  } else {
    r.kind = StepRecord::kReinflate;
    for (int i = 0; i < 3; ++i) {
      r.dx[i] = step.x_after(i) - step.x_before(i);
      for (int j = 0; j < 3; ++j) r.dP[3 * i + j] = step.P_after(i, j) - step.P_before(i, j);
    }
    ++reinflations_;
  }
  bool finite = std::isfinite(r.z) && std::isfinite(r.r);
  for (double v : r.H) finite = finite && std::isfinite(v);
  for (double v : r.dx) finite = finite && std::isfinite(v);
  for (double v : r.dP) finite = finite && std::isfinite(v);
  if (!finite) {
    fail("non-finite filter step at t = " + std::to_string(step.t_ns) + " ns");
    return;
  }
  if (std::fwrite(&r, sizeof r, 1, steps_f_) != 1) fail("cannot write the smoother's temporary file");
}

void SessionRecorder::on_sample(std::int64_t t_ns, double a_c, const double* extra, int n_extra) {
  if (!ok_) return;
  SampleRecord r;
  r.t_ns = t_ns;
  r.a_c = a_c;
  for (int i = 0; i < n_extra && i < n_extra_; ++i) r.extra[i] = extra[i];
  if (!std::isfinite(a_c)) {
    fail("non-finite classical acceleration at t = " + std::to_string(t_ns) + " ns");
    return;
  }
  ++samples_;
  double values[1 + kMaxExtra] = {r.a_c, r.extra[0], r.extra[1], r.extra[2]};
  const std::size_t n = 1 + static_cast<std::size_t>(n_extra_);
  const bool written = std::fwrite(&r.t_ns, sizeof r.t_ns, 1, samples_f_) == 1 &&
                       std::fwrite(values, sizeof(double), n, samples_f_) == n;
  if (!written) fail("cannot write the smoother's temporary file");
}

void SessionRecorder::on_fused(const hal::FusedOutput& o) {
  on_sample(o.t, o.accel * (1.0 + o.scale_factor) + o.bias);
}

}  // namespace qfusion::smoother
