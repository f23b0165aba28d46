#include "timeline.hpp"

namespace qfusion::smoother {

Timeline::Timeline(const SessionRecorder& rec)
    : samples_(rec.sample_file()), steps_(rec.step_file()), n_extra_(rec.n_extra()) {
  std::rewind(samples_);
  std::rewind(steps_);
  have_sample_ = read_sample(next_sample_);
  have_step_ = read_step(next_step_);
  if (have_sample_) last_t_ = next_sample_.t_ns;
}

bool Timeline::read_sample(SampleRecord& s) {
  double values[1 + kMaxExtra] = {};
  const std::size_t n = 1 + static_cast<std::size_t>(n_extra_);
  if (std::fread(&s.t_ns, sizeof s.t_ns, 1, samples_) != 1) return false;
  if (std::fread(values, sizeof(double), n, samples_) != n) {
    read_error_ = true;
    return false;
  }
  s.a_c = values[0];
  for (int i = 0; i < kMaxExtra; ++i) s.extra[i] = values[1 + i];
  return true;
}

bool Timeline::read_step(StepRecord& s) { return std::fread(&s, sizeof s, 1, steps_) == 1; }

bool Timeline::next(Item& item) {
  if (!have_sample_ && !have_step_) {
    item.kind = Kind::End;
    return false;
  }
  std::int64_t step_t = 0;
  if (have_step_) step_t = next_step_.t_ns > last_t_ ? next_step_.t_ns : last_t_;
  if (have_step_ && (!have_sample_ || step_t <= next_sample_.t_ns)) {
    item.kind = Kind::Step;
    item.t_ns = step_t;
    item.step = next_step_;
    if (have_sample_ && have_prev_ && next_sample_.t_ns > prev_sample_.t_ns) {
      const double f = static_cast<double>(step_t - prev_sample_.t_ns) /
                       static_cast<double>(next_sample_.t_ns - prev_sample_.t_ns);
      item.a = prev_sample_.a_c + f * (next_sample_.a_c - prev_sample_.a_c);
    } else {
      item.a = have_sample_ ? next_sample_.a_c : prev_sample_.a_c;
    }
    have_step_ = read_step(next_step_);
  } else {
    item.kind = Kind::Sample;
    item.t_ns = next_sample_.t_ns;
    item.a = next_sample_.a_c;
    item.sample = next_sample_;
    prev_sample_ = next_sample_;
    have_prev_ = true;
    have_sample_ = read_sample(next_sample_);
  }
  last_t_ = item.t_ns;
  return true;
}

}  // namespace qfusion::smoother
