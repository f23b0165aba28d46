// Logging and session recording off the real-time thread.
//
// The loop pushes fixed-size records into lock-free SPSC queues (never
// blocks, never allocates; a full queue drops the record and counts it): the
// recording's frames and edges into one (88-byte records, room for twice the
// default can.rx_burst_frames), text lines into a small one of their own.
// A thread with a small stack (SizedThread, kStackBytes) pops them and does
// the formatting and the file writes:
//   DIR/can.log     candump log (-l format) of every input frame, stamped with
//                   its mapped CLOCK_MONOTONIC receive time (floored to 1 us,
//                   exactly what the engine was given)
//   DIR/gpio.log    the GPIO edge log (protocol/gpio_log.hpp), with
//                   frames_before so replay interleaves exactly
//   DIR/out.log     candump log of the frames the daemon transmitted
//   text            log lines to stderr (or a file)
#pragma once

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <string>

#include "qfusion/linux/sized_thread.hpp"

#include "qfusion/linux/spsc_queue.hpp"
#include "qfusion/pipeline/pipeline.hpp"
#include "qfusion/protocol/can_codec.hpp"
#include "qfusion/protocol/gpio_log.hpp"

namespace qfusion::linux_backend {

// One recorded item: a frame (input or output) or an edge / health record.
struct LogRecord {
  enum class Kind : std::uint8_t { InputFrame, Edge, OutputFrame };
  Kind kind = Kind::InputFrame;
  std::int64_t t = 0;
  union {
    protocol::CanFrame frame;
    protocol::GpioEdge edge;
  };
  LogRecord() : frame{} {}
};

// One log line.
struct TextRecord {
  char text[160] = {};
};

class Recorder final : public pipeline::Record {
 public:
  static constexpr std::size_t kQueue = 8192;      // frames and edges
  static constexpr std::size_t kTextQueue = 64;    // log lines
  static constexpr std::size_t kStackBytes = 64 * 1024;

  Recorder() = default;
  ~Recorder() override;
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  // dir empty: no recording (text logging only). iface: name written in can.log.
  bool start(const std::string& dir, const std::string& iface, bool record_outputs, std::string& error);
  // Drains the queue and joins the thread, closing the files.
  void stop();

  // Real-time side (single producer): never blocks.
  void input_frame(std::int64_t t, const protocol::CanFrame& f);
  void edge(const protocol::GpioEdge& e);
  void output_frame(std::int64_t t, const protocol::CanFrame& f);
  void text(const char* fmt, ...) __attribute__((format(printf, 2, 3)));

  // pipeline::Record, the same records through the pipeline's calls.
  void item(const protocol::AssembledItem& it) override {
    if (it.kind == protocol::AssembledItem::Kind::Frame) input_frame(it.t, it.frame);
    else edge(it.edge);
  }
  void output(std::int64_t t, const protocol::CanFrame& f) override { output_frame(t, f); }
  void health(std::int64_t t, std::uint16_t flags, std::uint64_t frames_before) override {
    edge(protocol::health_record(t, flags, frames_before));
  }

  bool recording() const { return recording_; }
  std::uint64_t dropped() const { return q_.dropped() + text_q_.dropped(); }
  std::uint64_t written() const { return written_.load(std::memory_order_relaxed); }

 private:
  void run();
  void write_one(const LogRecord& r);
  bool write_pending();
  void wake();

  SpscQueue<LogRecord, kQueue> q_;
  SpscQueue<TextRecord, kTextQueue> text_q_;
  SizedThread th_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint32_t> kick_{0};  // bumped by text() and stop(), waited on when not recording
  std::atomic<std::uint64_t> written_{0};
  bool started_ = false;
  bool recording_ = false;
  bool record_outputs_ = false;
  char iface_[16] = {};
  std::FILE* can_ = nullptr;
  std::FILE* gpio_ = nullptr;
  std::FILE* out_ = nullptr;
};

}  // namespace qfusion::linux_backend
