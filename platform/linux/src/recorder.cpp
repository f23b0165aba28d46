#include "qfusion/linux/recorder.hpp"

#include <sys/stat.h>

#include <cerrno>
#include <chrono>
#include <cstdarg>
#include <cstring>
#include <thread>

#include "qfusion/protocol/candump.hpp"

namespace qfusion::linux_backend {

namespace {
// Writes a formatted line, adding the newline if the formatter did not.
void put_line(std::FILE* f, const char* line, int n) {
  if (n <= 0) return;
  std::fwrite(line, 1, static_cast<std::size_t>(n), f);
  if (line[n - 1] != '\n') std::fputc('\n', f);
}
}  // namespace

Recorder::~Recorder() { stop(); }

bool Recorder::start(const std::string& dir, const std::string& iface, bool record_outputs, std::string& error) {
  std::snprintf(iface_, sizeof iface_, "%s", iface.c_str());
  record_outputs_ = record_outputs;
  if (!dir.empty()) {
    if (mkdir(dir.c_str(), 0755) < 0 && errno != EEXIST) {
      error = "--record " + dir + ": " + std::strerror(errno);
      return false;
    }
    const std::string c = dir + "/can.log", g = dir + "/gpio.log", o = dir + "/out.log";
    can_ = std::fopen(c.c_str(), "w");
    gpio_ = std::fopen(g.c_str(), "w");
    out_ = record_outputs ? std::fopen(o.c_str(), "w") : nullptr;
    if (!can_ || !gpio_ || (record_outputs && !out_)) {
      error = "--record " + dir + ": cannot create can.log / gpio.log / out.log: " + std::strerror(errno);
      stop();
      return false;
    }
    std::fputs(protocol::kEdgeLogHeader, gpio_);
    recording_ = true;
  }
  stop_.store(false);
  if (!th_.start(kStackBytes, "qf-recorder", [](void* self) { static_cast<Recorder*>(self)->run(); }, this, error)) {
    stop();
    return false;
  }
  started_ = true;
  return true;
}

void Recorder::stop() {
  if (started_) {
    stop_.store(true, std::memory_order_release);
    wake();
    th_.join();
    started_ = false;
  }
  for (std::FILE** f : {&can_, &gpio_, &out_}) {
    if (*f) std::fclose(*f);
    *f = nullptr;
  }
  recording_ = false;
}

void Recorder::input_frame(std::int64_t t, const protocol::CanFrame& f) {
  if (!recording_) return;
  LogRecord r;
  r.kind = LogRecord::Kind::InputFrame;
  r.t = t;
  r.frame = f;
  q_.push(r);
}

void Recorder::edge(const protocol::GpioEdge& e) {
  if (!recording_) return;
  LogRecord r;
  r.kind = LogRecord::Kind::Edge;
  r.t = e.t;
  r.edge = e;
  q_.push(r);
}

void Recorder::output_frame(std::int64_t t, const protocol::CanFrame& f) {
  if (!recording_ || !record_outputs_) return;
  LogRecord r;
  r.kind = LogRecord::Kind::OutputFrame;
  r.t = t;
  r.frame = f;
  q_.push(r);
}

void Recorder::text(const char* fmt, ...) {
  TextRecord r;
  va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(r.text, sizeof r.text, fmt, ap);
  va_end(ap);
  if (!started_) {  // before start / after stop: write directly (not real-time)
    std::fprintf(stderr, "qfusiond: %s\n", r.text);
    return;
  }
  text_q_.push(r);
  wake();
}

// The consumer sleeps on kick_ only when nothing is recorded (below): with
// no waiter notify_one is a user-space check, not a system call.
void Recorder::wake() {
  kick_.fetch_add(1, std::memory_order_release);
  kick_.notify_one();
}

void Recorder::write_one(const LogRecord& r) {
  char line[192];
  switch (r.kind) {
    case LogRecord::Kind::InputFrame:
      if (can_) put_line(can_, line, protocol::format_candump_line(line, sizeof line, r.t, iface_, r.frame));
      break;
    case LogRecord::Kind::OutputFrame:
      if (out_) put_line(out_, line, protocol::format_candump_line(line, sizeof line, r.t, iface_, r.frame));
      break;
    case LogRecord::Kind::Edge:
      if (gpio_) put_line(gpio_, line, protocol::format_edge_line(line, sizeof line, r.edge));
      break;
  }
  written_.fetch_add(1, std::memory_order_relaxed);
}

// Everything queued so far; true if there was anything.
bool Recorder::write_pending() {
  bool any = false;
  TextRecord t;
  while (text_q_.pop(t)) {
    std::fprintf(stderr, "qfusiond: %s\n", t.text);
    written_.fetch_add(1, std::memory_order_relaxed);
    any = true;
  }
  LogRecord r;
  while (q_.pop(r)) {
    write_one(r);
    any = true;
  }
  return any;
}

void Recorder::run() {
  for (;;) {
    const std::uint32_t seen = kick_.load(std::memory_order_acquire);  // before the pops: no lost wakeup
    const bool any = write_pending();
    if (stop_.load(std::memory_order_acquire)) {
      write_pending();
      break;
    }
    if (!any) {
      for (std::FILE* f : {can_, gpio_, out_})
        if (f) std::fflush(f);
      // Recording: poll, so the frames of 20 ms are written in one go. Not
      // recording: only log lines come, rarely; block until one (or stop)
      // does instead of waking 50 times a second for nothing.
      if (recording_) std::this_thread::sleep_for(std::chrono::milliseconds(20));
      else kick_.wait(seen, std::memory_order_acquire);
    }
  }
  std::fflush(stderr);
}

}  // namespace qfusion::linux_backend
