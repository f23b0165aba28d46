// Periodic engine checkpoints, written off the real-time thread.
//
// The loop calls poll() often; once per period it copies the engine's
// fixed-size snapshot (plus CLOCK_REALTIME) into a slot of a lock-free SPSC
// queue: no allocation, no lock, no system call beyond clock_gettime (vDSO).
// A thread with a small stack (SizedThread, kStackBytes) pops the newest snapshot and does the slow part:
// serialise, write DIR/checkpoint.tmp, fsync, rename, fsync DIR
// (checkpoint_file.hpp). A full queue drops the snapshot and counts it (the
// next period brings a newer one). finish() takes a last snapshot at clean
// shutdown and waits until it is on disk.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>

#include <thread>

#include "qfusion/core/engine.hpp"
#include "qfusion/linux/sized_thread.hpp"
#include "qfusion/linux/spsc_queue.hpp"

namespace qfusion::linux_backend {

struct CheckpointerConfig {
  std::string dir;                 // paths.state_dir
  double period_s = 10.0;          // paths.checkpoint_period_s
  double max_age_s = 86400.0;      // paths.checkpoint_max_age_s
};

// TEST ONLY, read from the environment by start() and used only by the
// writer thread (never by poll()); unset in production:
//   QFUSION_TEST_CHECKPOINT_STEP_DELAY_MS=N  (0-1000) sleep N ms after the
//       write, after fsync(tmp) and after the rename: a slow writer, so a
//       kill or power cut lands mid-write often (the kill test, the HIL
//       power-cut test);
//   QFUSION_TEST_CHECKPOINT_TRACE=1  log "checkpoint #N on disk" to stderr
//       after each complete write (fsync of the directory returned), so a
//       power-cut test knows what must have survived.
struct CheckpointerTestHooks {
  int step_delay_ms = 0;
  bool trace = false;
};
// Parses the two variables; false (and error) on a malformed value.
bool checkpointer_test_hooks_from_env(CheckpointerTestHooks& hooks, std::string& error);

class Checkpointer {
 public:
  static constexpr std::size_t kQueue = 4;
  // Two snapshots and the serialised file on the stack (~3 KiB), stdio.
  static constexpr std::size_t kStackBytes = 64 * 1024;

  Checkpointer() = default;
  ~Checkpointer();
  Checkpointer(const Checkpointer&) = delete;
  Checkpointer& operator=(const Checkpointer&) = delete;

  // Creates DIR (mode 0750) if missing and starts the writer thread.
  bool start(const CheckpointerConfig& cfg, std::string& error);
  // Start-up: reads DIR/checkpoint and resumes the engine from it, or
  // refuses it (moved aside to checkpoint.bad) and leaves the engine fresh.
  // Returns the log line. Not real-time.
  std::string resume(core::Engine& engine);
  // Real-time side: snapshots when a period has passed since the last one.
  void poll(const core::Engine& engine, std::int64_t mono_now_ns);
  // Clean shutdown: one last snapshot, written before this returns.
  void finish(const core::Engine& engine);
  void stop();

  bool resumed() const { return resumed_; }
  std::uint64_t submitted() const { return seq_; }
  std::uint64_t written() const { return written_.load(std::memory_order_relaxed); }
  std::uint64_t failed() const { return failed_.load(std::memory_order_relaxed); }
  std::uint64_t dropped() const { return q_.dropped(); }

 private:
  void submit(const core::Engine& engine);
  void run();
  void wake();
  void write(const core::EngineSnapshot& s);

  CheckpointerConfig cfg_;
  CheckpointerTestHooks hooks_;
  SpscQueue<core::EngineSnapshot, kQueue> q_;
  SizedThread th_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint32_t> kick_{0};  // bumped by submit() and stop(), waited on by the writer
  std::atomic<std::uint64_t> written_{0}, failed_{0};
  bool started_ = false;
  bool resumed_ = false;
  bool failing_ = false;  // writer thread only: log transitions, not every failure
  std::int64_t period_ns_ = 0;
  std::int64_t next_ns_ = 0;
  std::uint64_t seq_ = 0;
};

}  // namespace qfusion::linux_backend
