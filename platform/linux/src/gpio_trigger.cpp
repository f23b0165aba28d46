#include "qfusion/linux/gpio_trigger.hpp"

#include <fcntl.h>
#include <gpiod.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstring>

namespace qfusion::linux_backend {

namespace {
std::string syserr(const std::string& what) { return what + ": " + std::strerror(errno); }

bool parse_offset(const std::string& s, unsigned& out) {
  if (s.empty()) return false;
  const char* b = s.data();
  const char* e = b + s.size();
  auto [p, ec] = std::from_chars(b, e, out);
  return ec == std::errc() && p == e;
}
}  // namespace

GpioTrigger::~GpioTrigger() { close(); }

void GpioTrigger::close() {
  if (line_) gpiod_line_release(line_);
  if (chip_) gpiod_chip_close(chip_);
  line_ = nullptr;
  chip_ = nullptr;
  fd_ = -1;
}

bool GpioTrigger::open(const GpioConfig& cfg, std::string& error) {
  close();
  chip_ = gpiod_chip_open_lookup(cfg.chip.c_str());
  if (!chip_) {
    error = syserr("gpio.chip '" + cfg.chip + "' not found (by name, path, number or label)");
    return false;
  }
  chip_name_ = gpiod_chip_name(chip_);
  chip_label_ = gpiod_chip_label(chip_);
  unsigned off = 0;
  if (parse_offset(cfg.line, off)) {
    if (off >= gpiod_chip_num_lines(chip_)) {
      error = "gpio.line " + cfg.line + " out of range: chip " + chip_name_ + " has " +
              std::to_string(gpiod_chip_num_lines(chip_)) + " lines";
      close();
      return false;
    }
    line_ = gpiod_chip_get_line(chip_, off);
  } else {
    line_ = gpiod_chip_find_line(chip_, cfg.line.c_str());
  }
  if (!line_) {
    error = syserr("gpio.line '" + cfg.line + "' not found on " + chip_name_ + " (" + chip_label_ + ")");
    close();
    return false;
  }
  offset_ = gpiod_line_offset(line_);

  gpiod_line_request_config rc{};
  rc.consumer = cfg.consumer.c_str();
  rc.request_type = GPIOD_LINE_REQUEST_EVENT_RISING_EDGE;
  rc.flags = 0;
  if (cfg.active_low) rc.flags |= GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW;
  if (cfg.bias == "disable") rc.flags |= GPIOD_LINE_REQUEST_FLAG_BIAS_DISABLE;
  else if (cfg.bias == "pull-up") rc.flags |= GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_UP;
  else if (cfg.bias == "pull-down") rc.flags |= GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_DOWN;
  else if (!cfg.bias.empty()) {
    error = "gpio.bias '" + cfg.bias + "': allowed are \"\", disable, pull-up, pull-down";
    close();
    return false;
  }
  if (gpiod_line_request(line_, &rc, 0) < 0) {
    error = syserr("request of rising-edge events on " + chip_name_ + " line " + std::to_string(offset_));
    gpiod_chip_close(chip_);
    chip_ = nullptr;
    line_ = nullptr;
    return false;
  }
  fd_ = gpiod_line_event_get_fd(line_);
  if (fd_ < 0) {
    error = syserr("gpiod_line_event_get_fd");
    close();
    return false;
  }
  // Non-blocking, so drain() can read until the queue is empty.
  const int fl = fcntl(fd_, F_GETFL);
  if (fl < 0 || fcntl(fd_, F_SETFL, fl | O_NONBLOCK) < 0) {
    error = syserr("O_NONBLOCK on the GPIO event fd");
    close();
    return false;
  }
  return true;
}

std::size_t GpioTrigger::drain(GpioEdge* out, std::size_t max) {
  std::size_t n = 0;
  gpiod_line_event ev[kKernelQueue];
  while (n < max) {
    const unsigned want = static_cast<unsigned>(max - n < kKernelQueue ? max - n : kKernelQueue);
    const int got = gpiod_line_event_read_multiple(line_, ev, want);
    if (got < 0) {
      if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) c_.read_errors++;
      break;
    }
    c_.reads++;
    if (static_cast<std::size_t>(got) == kKernelQueue) c_.full_reads++;
    for (int i = 0; i < got; ++i) {
      c_.events++;
      if (ev[i].event_type != GPIOD_LINE_EVENT_RISING_EDGE) {
        c_.falling++;
        continue;
      }
      out[n].t = static_cast<std::int64_t>(ev[i].ts.tv_sec) * 1'000'000'000 + ev[i].ts.tv_nsec;
      out[n].rising = true;
      ++n;
    }
    if (got == 0 || static_cast<unsigned>(got) < want) break;
  }
  return n;
}

}  // namespace qfusion::linux_backend
