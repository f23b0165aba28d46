// Records what a smoother needs of a session while the engine runs it: the
// bias filter's steps (as a core::FilterObserver) and the classical
// acceleration behind every fused output, streamed to two temporary files,
// so a day-long session costs disk, not memory (rts_smoother.hpp reads them).
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>

#include "qfusion/core/filter_observer.hpp"
#include "qfusion/hal/events.hpp"

namespace qfusion::smoother {

inline constexpr int kMaxExtra = 3;  // caller's values carried with each sample (e.g. the truth)

// On disk: t_ns, a_c, then n_extra of extra (SessionRecorder::n_extra).
struct SampleRecord {
  std::int64_t t_ns = 0;
  double a_c = 0.0;  // the classical acceleration the engine integrated (held samples held)
  double extra[kMaxExtra] = {};
};

struct StepRecord {
  enum Kind : std::int32_t { kUpdate = 0, kReinflate = 1 };
  std::int64_t t_ns = 0;
  std::int32_t kind = kUpdate;
  std::int32_t pad = 0;
  double z = 0.0;
  double H[3] = {};
  double r = 0.0;
  double dx[3] = {};  // Reinflate: x_after - x_before
  double dP[9] = {};  // Reinflate: P_after - P_before (row-major)
};

class SessionRecorder final : public core::FilterObserver {
 public:
  SessionRecorder();
  ~SessionRecorder() override;
  SessionRecorder(const SessionRecorder&) = delete;
  SessionRecorder& operator=(const SessionRecorder&) = delete;

  // false (with err) when a temporary file cannot be created. n_extra:
  // how many of the caller's values each sample carries (0..kMaxExtra).
  bool open(std::string& err, int n_extra = 0);
  int n_extra() const { return n_extra_; }

  void on_filter_step(const core::FilterStep& step) override;
  void on_sample(std::int64_t t_ns, double a_c, const double* extra = nullptr, int n_extra = 0);
  // The classical acceleration behind a fused output: a_c = accel (1 + s) + b.
  void on_fused(const hal::FusedOutput& o);

  bool ok() const { return ok_; }  // false after a write error or a non-finite input
  const std::string& error() const { return error_; }
  std::uint64_t samples() const { return samples_; }
  std::uint64_t updates() const { return updates_; }
  std::uint64_t reinflations() const { return reinflations_; }
  bool have_initial() const { return have_initial_; }
  const core::FilterStep::Vec& x0() const { return x0_; }
  const core::FilterStep::Mat& P0() const { return P0_; }

  std::FILE* sample_file() const { return samples_f_; }
  std::FILE* step_file() const { return steps_f_; }

 private:
  void fail(const std::string& what);

  int n_extra_ = 0;
  std::FILE* samples_f_ = nullptr;
  std::FILE* steps_f_ = nullptr;
  bool ok_ = false;
  std::string error_;
  std::uint64_t samples_ = 0;
  std::uint64_t updates_ = 0;
  std::uint64_t reinflations_ = 0;
  bool have_initial_ = false;  // the filter's state before its first step
  core::FilterStep::Vec x0_ = core::FilterStep::Vec::Zero();
  core::FilterStep::Mat P0_ = core::FilterStep::Mat::Zero();
};

}  // namespace qfusion::smoother
