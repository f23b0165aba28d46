// [loop], [realtime], [paths], [recording], [output]: how the daemon runs.
#include "sections.hpp"

namespace qfusion::config::detail {

void read_runtime(Reader& top, DaemonConfig& c) {
  {
    Reader r = top.sub("loop");
    r.number("hold_s", c.loop.hold_s, 0.0, 1.0, "0 .. 1 s");
    r.number("tick_s", c.loop.tick_s, 0.01, 60.0, "0.01 .. 60 s");
    r.number("input_timeout_s", c.loop.input_timeout_s, 0.01, 3600.0, "0.01 .. 3600 s");
    r.number("duration_s", c.loop.duration_s, 0.0, 1e7, "0 (until a signal) .. 1e7 s");
    r.finish();
  }
  {
    Reader r = top.sub("realtime");
    r.integer("sched_fifo_priority", c.realtime.sched_fifo_priority, 0, 99, "0 (SCHED_OTHER) .. 99 (SCHED_FIFO priority)");
    r.integer("cpu", c.realtime.cpu, -1, 1023, "-1 (no affinity) .. 1023");
    r.boolean("mlockall", c.realtime.mlockall);
    r.boolean("mlock_on_fault", c.realtime.mlock_on_fault);
    r.integer("prefault_stack_kb", c.realtime.prefault_stack_kb, 0, 65536, "0 .. 65536 KiB");
    r.finish();
  }
  {
    Reader r = top.sub("paths");
    r.string("state_dir", c.paths.state_dir, 4096, true, "a directory path (empty: no checkpoints)");
    r.string("log_dir", c.paths.log_dir, 4096, true, "a directory path (empty: stderr)");
    r.number("checkpoint_period_s", c.paths.checkpoint_period_s, 0.01, 86400.0, "0.01 .. 86400 s");
    r.number("checkpoint_max_age_s", c.paths.checkpoint_max_age_s, 1.0, 1e9, "1 .. 1e9 s");
    r.finish();
  }
  {
    Reader r = top.sub("recording");
    r.boolean("enabled", c.recording.enabled);
    r.string("dir", c.recording.dir, 4096, false, "a non-empty directory path");
    r.boolean("outputs", c.recording.outputs);
    r.finish();
  }
  {
    Reader r = top.sub("output");
    r.integer("decimation", c.output.decimation, 1, OutputSettings::kMaxDecimation,
              "1 (a fused frame per classical sample) .. 1000 (one per 1000 samples)");
    r.number("navigation_rate_hz", c.output.navigation_rate_hz, 0.0, 1e6,
             "0 (no navigation frames) .. 1e6 Hz, the classical rate divided by a whole number");
    r.finish();
  }
}

}  // namespace qfusion::config::detail
