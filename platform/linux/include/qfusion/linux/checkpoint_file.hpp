// Checkpoint files: the core's byte format (core/checkpoint.hpp) on disk.
//
// Writing is crash-safe: DIR/checkpoint.tmp is written in full, fsync()ed,
// rename()d over DIR/checkpoint (atomic on POSIX file systems), then DIR is
// fsync()ed so the rename itself is durable. A kill or power cut at any
// point leaves DIR/checkpoint either the old or the new checkpoint, never a
// mixture; a leftover checkpoint.tmp is never read (and is overwritten by
// the next write). Not real-time: called from the writer thread and at start.
#pragma once

#include <cstdint>
#include <string>

#include "qfusion/core/checkpoint.hpp"
#include "qfusion/core/config.hpp"

namespace qfusion::linux_backend {

std::string checkpoint_path(const std::string& dir);      // DIR/checkpoint
std::string checkpoint_tmp_path(const std::string& dir);  // DIR/checkpoint.tmp

// Atomic replace of DIR/checkpoint; error names the step and the errno text.
// step_delay_ms is for tests only (0 in production): a sleep after the
// write, after fsync(tmp) and after the rename, which widens the windows a
// kill or power cut must be survived in (Checkpointer reads it from
// QFUSION_TEST_CHECKPOINT_STEP_DELAY_MS).
bool write_checkpoint_file(const std::string& dir, const core::EngineSnapshot& s, std::string& error,
                           int step_delay_ms = 0);

struct LoadedCheckpoint {
  enum class Result : std::uint8_t { Ok, Missing, Unreadable, Invalid };
  Result result = Result::Missing;
  core::CheckpointStatus status = core::CheckpointStatus::Ok;  // for Invalid
  core::EngineSnapshot snap{};                                  // for Ok
  std::string error;                                            // for Unreadable / Invalid
};
LoadedCheckpoint read_checkpoint_file(const std::string& path);

// Renames a refused checkpoint to PATH.bad (replacing an older one).
bool move_aside(const std::string& path, std::string& moved_to, std::string& error);

// The start-up decision: resume from `loaded` or start fresh, and why.
struct ResumeDecision {
  bool resume = false;
  bool move_aside = false;  // refused: keep it for inspection, out of the way
  double age_s = 0.0;       // wall-clock time since the checkpoint was taken
  double outage_s = 0.0;    // what the covariance is propagated over (<= max_age_s)
  std::string message;      // one log line
};
ResumeDecision decide_resume(const LoadedCheckpoint& loaded, const std::string& path, const core::EngineConfig& cfg,
                             std::int64_t wall_now_ns, double max_age_s);

std::int64_t wall_now_ns();  // CLOCK_REALTIME

// Multi-line human-readable dump (qfusiond --check-checkpoint).
std::string describe(const core::EngineSnapshot& s);

}  // namespace qfusion::linux_backend
