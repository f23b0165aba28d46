#include "qfusion/linux/clock_map.hpp"

#include <time.h>

namespace qfusion::linux_backend {

namespace {
Ns read_ns(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<Ns>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}
}  // namespace

Ns mono_now() { return read_ns(CLOCK_MONOTONIC); }
Ns real_now() { return read_ns(CLOCK_REALTIME); }

ClockPair read_clock_pair() {
  ClockPair p;
  p.mono_before = read_ns(CLOCK_MONOTONIC);
  p.real = read_ns(CLOCK_REALTIME);
  p.mono_after = read_ns(CLOCK_MONOTONIC);
  return p;
}

ClockPair best_clock_pair(int tries) {
  ClockPair best = read_clock_pair();
  for (int i = 1; i < tries; ++i) {
    const ClockPair p = read_clock_pair();
    if (p.gap() < best.gap()) best = p;
  }
  return best;
}

void ClockMapper::init_from(const ClockPair& p) {
  offset_ = p.offset();
  init_ = true;
  want_update_ = false;
  stats_.last_gap = p.gap();
  stats_.last_delta = 0;
}

void ClockMapper::init() { init_from(best_clock_pair(cfg_.tries)); }

void ClockMapper::update_from(const ClockPair& p) {
  if (!init_) {
    init_from(p);
    return;
  }
  const Ns target = p.offset();
  const Ns delta = target - offset_;
  stats_.updates++;
  stats_.last_gap = p.gap();
  stats_.last_delta = delta;
  const Ns mag = delta < 0 ? -delta : delta;
  if (mag > cfg_.step_threshold) {
    offset_ = target;  // the realtime clock was stepped: follow at once
    stats_.steps++;
  } else if (delta > cfg_.max_slew) {
    offset_ += cfg_.max_slew;
  } else if (delta < -cfg_.max_slew) {
    offset_ -= cfg_.max_slew;
  } else {
    offset_ = target;
  }
  want_update_ = false;
}

void ClockMapper::update() { update_from(best_clock_pair(cfg_.tries)); }

bool ClockMapper::map(Ns realtime_stamp, Ns mono_read, Ns& out) {
  const Ns m = realtime_stamp - offset_;
  if (!init_ || m > mono_read + cfg_.max_future || m < mono_read - cfg_.max_age) {
    stats_.refused++;
    want_update_ = true;
    out = mono_read;
    return false;
  }
  // A stamp cannot be later than the moment we read it back (the offset
  // estimate has gap/2 of error): clamp.
  out = m > mono_read ? mono_read : m;
  return true;
}

}  // namespace qfusion::linux_backend
