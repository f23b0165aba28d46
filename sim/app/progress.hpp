// A progress line with ETA on stderr for long studies: silent for the first
// second and refreshed at most 4 times a second, so short runs print nothing.
#pragma once

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>

namespace qfusion::sim::app {

class ProgressLine {
 public:
  ProgressLine(bool enabled, std::string what, std::string unit)
      : enabled_(enabled), what_(std::move(what)), unit_(std::move(unit)), start_(Clock::now()), last_(start_) {}

  void update(std::uint64_t done, std::uint64_t total) {
    if (!enabled_ || total == 0) return;
    const auto now = Clock::now();
    const double elapsed = seconds(now - start_);
    if (elapsed < 1.0 || (shown_ && seconds(now - last_) < 0.25 && done < total)) return;
    last_ = now;
    shown_ = true;
    const double f = static_cast<double>(done) / static_cast<double>(total);
    const double eta = done > 0 ? elapsed * (1.0 - f) / f : 0.0;
    std::fprintf(stderr, "\r%s: %llu/%llu %s (%5.1f%%)  elapsed %.0f s  ETA %.0f s   ", what_.c_str(),
                 static_cast<unsigned long long>(done), static_cast<unsigned long long>(total), unit_.c_str(),
                 100.0 * f, elapsed, eta);
    std::fflush(stderr);
  }

  void finish() {
    if (shown_) {
      std::fprintf(stderr, "\n");
      std::fflush(stderr);
    }
  }

 private:
  using Clock = std::chrono::steady_clock;
  static double seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }
  bool enabled_;
  bool shown_ = false;
  std::string what_;
  std::string unit_;
  Clock::time_point start_;
  Clock::time_point last_;
};

}  // namespace qfusion::sim::app
