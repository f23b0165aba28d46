// Real-time set-up done once before the loop starts. Each step that is not
// permitted (no CAP_SYS_NICE / CAP_IPC_LOCK, a container, RLIMIT_MEMLOCK...)
// is reported and skipped: the daemon still runs, with worse latency.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace qfusion::linux_backend {

struct RtConfig {
  bool lock_memory = true;      // mlockall(MCL_CURRENT | MCL_FUTURE)
  bool lock_on_fault = true;    // ... | MCL_ONFAULT: lock pages when first touched
  int fifo_priority = 0;        // SCHED_FIFO priority 1..99; 0 = leave the policy alone
  int cpu = -1;                 // pin the loop thread to this CPU; -1 = no pinning
  std::size_t stack_prefault = 256 * 1024;  // bytes of stack touched up front
};

struct RtReport {
  bool memory_locked = false;
  bool fifo = false;
  bool pinned = false;
  std::size_t prefaulted = 0;
  std::vector<std::string> warnings;  // one per step that could not be done
};

// Applies cfg to the calling thread (call it from the loop thread).
RtReport apply_rt(const RtConfig& cfg);

}  // namespace qfusion::linux_backend
