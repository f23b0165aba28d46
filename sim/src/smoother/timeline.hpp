// The recorded session as one time-ordered stream: the classical samples
// and the filter steps merged (a step at a sample's time comes first, as the
// engine applies it before that sample's output), each step at its engine
// time but never before the previous item (a re-acquisition is reported at
// the classical sample that triggered it, and the shots that sample closes
// come after it), with the classical acceleration at each item's time.
#pragma once

#include <cstdint>
#include <cstdio>

#include "qfusion/smoother/session_recorder.hpp"

namespace qfusion::smoother {

class Timeline {
 public:
  enum class Kind { Sample, Step, End };
  struct Item {
    Kind kind = Kind::End;
    std::int64_t t_ns = 0;
    double a = 0.0;  // classical acceleration at t (between samples: the straight line)
    SampleRecord sample{};
    StepRecord step{};
  };

  // Rewinds both files of rec.
  explicit Timeline(const SessionRecorder& rec);
  bool next(Item& item);  // false at the end
  bool read_error() const { return read_error_; }

 private:
  bool read_sample(SampleRecord& s);
  bool read_step(StepRecord& s);

  std::FILE* samples_;
  std::FILE* steps_;
  int n_extra_;
  bool have_sample_ = false, have_step_ = false, have_prev_ = false;
  bool read_error_ = false;
  SampleRecord next_sample_{}, prev_sample_{};
  StepRecord next_step_{};
  std::int64_t last_t_ = INT64_MIN;
};

}  // namespace qfusion::smoother
