#include "qfusion/monitor/playback_clock.hpp"

#include <cmath>

namespace qfusion::monitor {

PlaybackClock::PlaybackClock(std::int64_t log_start_ns, std::int64_t wall_start_ns, double speed)
    : log_start_(log_start_ns), wall_start_(wall_start_ns), speed_(std::isfinite(speed) && speed > 0 ? speed : 1.0) {}

std::int64_t PlaybackClock::log_now(std::int64_t wall_ns) const {
  const std::int64_t w = paused_ ? paused_at_ : wall_ns;
  if (w <= wall_start_) return log_start_;
  return log_start_ + static_cast<std::int64_t>(static_cast<double>(w - wall_start_) * speed_);
}

std::int64_t PlaybackClock::wall_at(std::int64_t log_ns) const {
  if (log_ns <= log_start_) return wall_start_;
  return wall_start_ + static_cast<std::int64_t>(std::ceil(static_cast<double>(log_ns - log_start_) / speed_));
}

void PlaybackClock::toggle_pause(std::int64_t wall_ns) {
  if (!paused_) {
    paused_at_ = wall_ns;
  } else if (wall_ns > paused_at_) {
    wall_start_ += wall_ns - paused_at_;  // the log resumes where it stopped
  }
  paused_ = !paused_;
}

}  // namespace qfusion::monitor
