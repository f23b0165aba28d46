// Absolute-deadline sleeps on CLOCK_MONOTONIC for qfusion-sim-feed's pacing:
// every event waits for its own time from one start, so delays never add up.
#pragma once

#include <time.h>

#include <cerrno>
#include <cstdint>

namespace qfusion::sim_feed {

inline void sleep_until(std::int64_t t_ns) {
  timespec ts{};
  ts.tv_sec = static_cast<decltype(ts.tv_sec)>(t_ns / 1'000'000'000);  // 32-bit time_t on armhf
  ts.tv_nsec = static_cast<decltype(ts.tv_nsec)>(t_ns % 1'000'000'000);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

}  // namespace qfusion::sim_feed
