// The monitor's screen as text lines (pure: the ncurses view only paints
// them), so the layout is the same under test, in a snapshot and on a tty.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "qfusion/monitor/monitor_state.hpp"

namespace qfusion::monitor {

// What the screen shows besides the model's state.
struct ScreenInfo {
  std::string source;           // "vcan0" or "candump FILE"
  double speed = 1.0;           // recordings only
  bool recording = false;
  bool paused = false;
  bool ended = false;           // the recording played to its end
  std::int64_t age_ns = 0;      // since the last good frame
  bool stale = true;
  std::uint64_t source_errors = 0;  // unparsable log lines / socket read errors
};

inline constexpr int kMinColumns = 80;
inline constexpr int kMinRows = 24;

// Exactly `rows` lines, none longer than `cols`. A terminal below
// kMinColumns x kMinRows gets a one-line request for a larger one.
std::vector<std::string> screen_lines(const MonitorState& s, const ScreenInfo& info, int cols, int rows);

// The key = value snapshot (--dump): counts, last values, decisions.
std::string snapshot_text(const MonitorState& s, const ScreenInfo& info);

}  // namespace qfusion::monitor
