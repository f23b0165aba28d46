// Maps wall time onto a recording's own time for paced playback: the log's
// first stamp plays at start, later ones at their offset divided by speed;
// paused time does not advance the log. Pure arithmetic (times passed in).
#pragma once

#include <cstdint>

namespace qfusion::monitor {

class PlaybackClock {
 public:
  // speed: log seconds per wall second (> 0; anything else plays at 1).
  PlaybackClock(std::int64_t log_start_ns, std::int64_t wall_start_ns, double speed);

  // The log time that is due at wall_ns.
  std::int64_t log_now(std::int64_t wall_ns) const;
  // The wall time at which log_ns is due (while not paused).
  std::int64_t wall_at(std::int64_t log_ns) const;
  void toggle_pause(std::int64_t wall_ns);
  bool paused() const { return paused_; }
  double speed() const { return speed_; }

 private:
  std::int64_t log_start_;
  std::int64_t wall_start_;  // shifted by every pause
  double speed_;
  bool paused_ = false;
  std::int64_t paused_at_ = 0;
};

}  // namespace qfusion::monitor
