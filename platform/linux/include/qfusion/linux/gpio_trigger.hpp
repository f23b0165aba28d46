// The interferometer's photodetector trigger on a GPIO line (libgpiod 1.6,
// v1 C API): rising-edge events with kernel CLOCK_MONOTONIC timestamps
// (the v1 line-event uAPI stamps with ktime_get_ns() since Linux 5.7).
//
// The chip is found by name ("gpiochip3"), path, number or label
// (gpiod_chip_open_lookup), the line by offset or by name. The event fd is
// made non-blocking and goes into the loop's epoll set; drain() reads ALL
// pending events on each wakeup with gpiod_line_event_read_multiple (the
// kernel's per-line queue holds only 16: a slow reader loses edges).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

struct gpiod_chip;
struct gpiod_line;

namespace qfusion::linux_backend {

struct GpioConfig {
  std::string chip;       // name, path, number or label
  std::string line;       // offset ("3") or line name ("AI_TRIGGER")
  std::string consumer = "qfusiond";
  std::string bias;       // "" (as is), "disable", "pull-up", "pull-down"
  bool active_low = false;
};

struct GpioEdge {
  std::int64_t t = 0;     // kernel stamp, CLOCK_MONOTONIC ns
  bool rising = true;
};

struct GpioCounters {
  std::uint64_t events = 0;
  std::uint64_t reads = 0;
  std::uint64_t full_reads = 0;   // reads that returned a full kernel queue (16): edges may be lost
  std::uint64_t read_errors = 0;
  std::uint64_t falling = 0;      // unexpected falling edges (ignored)
};

class GpioTrigger {
 public:
  static constexpr std::size_t kKernelQueue = 16;

  GpioTrigger() = default;
  ~GpioTrigger();
  GpioTrigger(const GpioTrigger&) = delete;
  GpioTrigger& operator=(const GpioTrigger&) = delete;

  bool open(const GpioConfig& cfg, std::string& error);
  void close();

  int fd() const { return fd_; }
  // Chip name / label and line offset actually used.
  const std::string& chip_name() const { return chip_name_; }
  const std::string& chip_label() const { return chip_label_; }
  unsigned offset() const { return offset_; }

  // Reads every pending event (until the fd would block or `max` edges);
  // returns the number of rising edges written to out.
  std::size_t drain(GpioEdge* out, std::size_t max);

  const GpioCounters& counters() const { return c_; }

 private:
  gpiod_chip* chip_ = nullptr;
  gpiod_line* line_ = nullptr;
  int fd_ = -1;
  unsigned offset_ = 0;
  std::string chip_name_;
  std::string chip_label_;
  GpioCounters c_{};
};

}  // namespace qfusion::linux_backend
