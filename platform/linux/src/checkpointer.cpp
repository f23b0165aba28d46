#include "qfusion/linux/checkpointer.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "qfusion/linux/checkpoint_file.hpp"

namespace qfusion::linux_backend {

bool checkpointer_test_hooks_from_env(CheckpointerTestHooks& hooks, std::string& error) {
  hooks = CheckpointerTestHooks{};
  const char* delay = std::getenv("QFUSION_TEST_CHECKPOINT_STEP_DELAY_MS");
  if (delay != nullptr && *delay != '\0') {
    char* end = nullptr;
    errno = 0;
    const long v = std::strtol(delay, &end, 10);
    if (errno != 0 || *end != '\0' || v < 0 || v > 1000) {
      error = std::string("QFUSION_TEST_CHECKPOINT_STEP_DELAY_MS = '") + delay + "': expected 0-1000 (ms)";
      return false;
    }
    hooks.step_delay_ms = static_cast<int>(v);
  }
  const char* trace = std::getenv("QFUSION_TEST_CHECKPOINT_TRACE");
  if (trace != nullptr && *trace != '\0') {
    if (std::strcmp(trace, "0") != 0 && std::strcmp(trace, "1") != 0) {
      error = std::string("QFUSION_TEST_CHECKPOINT_TRACE = '") + trace + "': expected 0 or 1";
      return false;
    }
    hooks.trace = trace[0] == '1';
  }
  return true;
}

Checkpointer::~Checkpointer() { stop(); }

bool Checkpointer::start(const CheckpointerConfig& cfg, std::string& error) {
  cfg_ = cfg;
  if (!checkpointer_test_hooks_from_env(hooks_, error)) return false;
  if (::mkdir(cfg.dir.c_str(), 0750) != 0 && errno != EEXIST) {
    error = "paths.state_dir " + cfg.dir + ": cannot create: " + std::strerror(errno);
    return false;
  }
  struct stat st{};
  if (::stat(cfg.dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) {
    error = "paths.state_dir " + cfg.dir + ": not a directory";
    return false;
  }
  if (::access(cfg.dir.c_str(), W_OK | X_OK) != 0) {
    error = "paths.state_dir " + cfg.dir + ": not writable by this user: " + std::strerror(errno);
    return false;
  }
  period_ns_ = static_cast<std::int64_t>(std::llround(cfg.period_s * 1e9));
  next_ns_ = 0;
  stop_.store(false);
  if (!th_.start(kStackBytes, "qf-checkpoint", [](void* self) { static_cast<Checkpointer*>(self)->run(); }, this,
                 error))
    return false;
  started_ = true;
  return true;
}

std::string Checkpointer::resume(core::Engine& engine) {
  const std::string path = checkpoint_path(cfg_.dir);
  const LoadedCheckpoint l = read_checkpoint_file(path);
  const ResumeDecision d = decide_resume(l, path, engine.config(), wall_now_ns(), cfg_.max_age_s);
  std::string msg = d.message;
  if (d.resume) {
    resumed_ = engine.resume(l.snap, d.outage_s);
    if (resumed_) seq_ = l.snap.sequence;  // numbering continues across runs
    if (!resumed_) msg = "checkpoint refused by the engine (unconfigured); starting fresh";
  } else if (d.move_aside) {
    std::string moved, err;
    msg += move_aside(path, moved, err) ? " (moved aside to " + moved + ")" : " (" + err + ")";
  }
  return msg;
}

void Checkpointer::poll(const core::Engine& engine, std::int64_t mono_now_ns) {
  if (!started_) return;
  if (next_ns_ == 0) next_ns_ = mono_now_ns + period_ns_;
  if (mono_now_ns < next_ns_) return;
  next_ns_ = mono_now_ns + period_ns_;
  submit(engine);
}

void Checkpointer::submit(const core::Engine& engine) {
  core::EngineSnapshot s;
  engine.snapshot(s);
  s.wall_ns = wall_now_ns();
  s.sequence = ++seq_;
  q_.push(s);
  wake();
}

// The writer blocks on kick_ between snapshots (one per period) rather than
// polling every few ms; with no waiter notify_one makes no system call.
void Checkpointer::wake() {
  kick_.fetch_add(1, std::memory_order_release);
  kick_.notify_one();
}

void Checkpointer::finish(const core::Engine& engine) {
  if (!started_) return;
  // Not real-time any more: wait for a free slot rather than drop the last one.
  while (q_.size_approx() >= kQueue) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  submit(engine);
  stop();
}

void Checkpointer::stop() {
  if (!started_) return;
  stop_.store(true, std::memory_order_release);
  wake();
  th_.join();
  started_ = false;
}

void Checkpointer::write(const core::EngineSnapshot& s) {
  std::string err;
  if (write_checkpoint_file(cfg_.dir, s, err, hooks_.step_delay_ms)) {
    written_.fetch_add(1, std::memory_order_relaxed);
    if (hooks_.trace)
      std::fprintf(stderr, "qfusiond: checkpoint #%llu on disk\n", static_cast<unsigned long long>(s.sequence));
    if (failing_) std::fprintf(stderr, "qfusiond: checkpoint: writing again (#%llu)\n",
                               static_cast<unsigned long long>(s.sequence));
    failing_ = false;
    return;
  }
  failed_.fetch_add(1, std::memory_order_relaxed);
  if (!failing_) std::fprintf(stderr, "qfusiond: checkpoint: %s (the previous checkpoint stays)\n", err.c_str());
  failing_ = true;
}

void Checkpointer::run() {
  core::EngineSnapshot s, newest;
  for (;;) {
    const std::uint32_t seen = kick_.load(std::memory_order_acquire);  // before the pops: no lost wakeup
    // Only the newest of what is queued matters: older ones are superseded.
    bool any = false;
    while (q_.pop(s)) {
      newest = s;
      any = true;
    }
    if (any) write(newest);
    if (stop_.load(std::memory_order_acquire)) {
      any = false;
      while (q_.pop(s)) {
        newest = s;
        any = true;
      }
      if (any) write(newest);
      break;
    }
    if (!any) kick_.wait(seen, std::memory_order_acquire);
  }
}

}  // namespace qfusion::linux_backend
