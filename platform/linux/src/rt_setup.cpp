#include "qfusion/linux/rt_setup.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstring>

namespace qfusion::linux_backend {

namespace {

std::string err(const char* what, int e) { return std::string(what) + ": " + std::strerror(e); }

// Touches `bytes` of stack so the pages are resident (and, with mlockall,
// locked) before the loop: no page fault on a deep call later.
__attribute__((noinline)) std::size_t prefault_stack(std::size_t bytes) {
  constexpr std::size_t kChunk = 16 * 1024;
  volatile unsigned char buf[kChunk];
  for (std::size_t i = 0; i < kChunk; i += 4096) buf[i] = 0;
  buf[kChunk - 1] = 0;
  const std::size_t here = kChunk + (buf[0] & 1u);  // read back: the stores are not dead
  if (bytes <= kChunk) return here;
  return here + prefault_stack(bytes - kChunk);
}

}  // namespace

RtReport apply_rt(const RtConfig& cfg) {
  RtReport r;
  if (cfg.lock_memory) {
    // MCL_ONFAULT: what is resident stays, what is touched later is locked
    // then; library pages the daemon never runs are not read in and pinned
    // (1.6 MiB of libstdc++, libc, libm in the HIL VM). The loop's own memory is touched
    // before it starts (buffers at construction, the stack prefault below).
    const int flags = MCL_CURRENT | MCL_FUTURE | (cfg.lock_on_fault ? MCL_ONFAULT : 0);
    if (mlockall(flags) == 0) {
      r.memory_locked = true;
    } else {
      r.warnings.push_back(err("mlockall(MCL_CURRENT|MCL_FUTURE) not permitted, memory may page", errno));
    }
  }
  if (cfg.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(static_cast<std::size_t>(cfg.cpu), &set);
    const int rc = pthread_setaffinity_np(pthread_self(), sizeof set, &set);
    if (rc == 0) {
      r.pinned = true;
    } else {
      r.warnings.push_back(err(("CPU affinity " + std::to_string(cfg.cpu) + " refused").c_str(), rc));
    }
  }
  if (cfg.fifo_priority > 0) {
    sched_param sp{};
    sp.sched_priority = cfg.fifo_priority;
    const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    if (rc == 0) {
      r.fifo = true;
    } else {
      r.warnings.push_back(
          err(("SCHED_FIFO priority " + std::to_string(cfg.fifo_priority) + " not permitted").c_str(), rc));
    }
  }
  if (cfg.stack_prefault > 0) r.prefaulted = prefault_stack(cfg.stack_prefault);
  return r;
}

}  // namespace qfusion::linux_backend
