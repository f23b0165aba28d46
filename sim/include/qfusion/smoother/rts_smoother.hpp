// Fixed-interval Rauch-Tung-Striebel smoother over a recorded session
// (session_recorder.hpp): the bias filter's own model and steps, augmented
// with the integrated output error (augmented_model.hpp), smoothed over the
// whole session; smoothed bias, scale factor, acceleration, velocity and
// position with their sigma at every classical sample.
//
// Three passes over the temporary files, memory independent of the length:
// forward (the filter again, one node per accepted shot, to a node file),
// backward (RTS over the nodes, to a second file), forward (the RTS
// interpolation at every sample between two nodes, to the sink).
// docs/method.md, "Smoothing a recorded session".
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "qfusion/core/config.hpp"
#include "qfusion/smoother/augmented_model.hpp"
#include "qfusion/smoother/session_recorder.hpp"

namespace qfusion::smoother {

struct SmootherConfig {
  double gm_tau_s = 2000.0;
  double gm_sigma = 1e-3;
  double classical_sigma = 1.4e-3;  // white noise per sample: its own velocity random walk adds
};

// From the engine configuration the session ran with.
SmootherConfig smoother_config(const core::EngineConfig& cfg);

struct SmoothedSample {
  std::int64_t t_ns = 0;
  double a_c = 0.0;
  double bias = 0.0, bias_sigma = 0.0;
  double scale_factor = 0.0, scale_factor_sigma = 0.0;
  double accel = 0.0, accel_sigma = 0.0;
  double velocity = 0.0, velocity_sigma = 0.0;
  double position = 0.0, position_sigma = 0.0;
  double extra[kMaxExtra] = {};
  // The smoothed augmented state and covariance (tests).
  Vec5 x = Vec5::Zero();
  Mat5 P = Mat5::Zero();
};

class SmoothedSink {
 public:
  virtual ~SmoothedSink() = default;
  virtual void on_smoothed(const SmoothedSample& s) = 0;
  // The forward pass's state right after each accepted shot (tests: it
  // must be the engine's filter again).
  virtual void on_forward_node(std::int64_t /*t_ns*/, const Vec5& /*x*/, const Mat5& /*P*/) {}
};

struct SmoothResult {
  bool ok = false;
  std::string error;
  std::uint64_t samples = 0;
  std::uint64_t nodes = 0;  // accepted shots
};

// progress (optional): the fraction done, now and then.
SmoothResult smooth_session(const SessionRecorder& rec, const SmootherConfig& cfg, SmoothedSink& sink,
                            const std::function<void(double)>& progress = {});

}  // namespace qfusion::smoother
