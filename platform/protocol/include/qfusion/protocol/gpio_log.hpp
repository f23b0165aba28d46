// The GPIO edge log: one trigger edge per line, the companion of the candump
// log in a session recording (docs/can-protocol.md, "Recording").
//
//   # qfusion-gpio-edges v1
//   # t_mono_ns chip line edge seq frames_before
//   1234567890123 gpiochip0 17 rising 0 412
//
//   t_mono_ns      CLOCK_MONOTONIC time of the edge, integer nanoseconds (the
//                  kernel's line-event stamp), decimal, >= 0
//   chip           gpiochip name or label as configured (no whitespace, <= 31 chars)
//   line           line offset (decimal) on that chip
//   edge           "rising", "falling", or "health" (a health record, below)
//   seq            trigger seq the daemon gave the edge (rising edges counted
//                  from 0, advanced over missed edges); falling edges repeat the
//                  seq of the last rising one. Replay uses it (EventAssembler).
//   frames_before  optional: number of CAN frames of the companion candump log
//                  that the daemon processed before this edge. With it, replay
//                  interleaves frames and edges exactly as the live run did;
//                  without it, they are merged by time (EventAssembler rules).
//
// Health records: "<t_mono_ns> <chip> <line> health <flags> <frames_before>"
// carry, in the seq column, the environment health flags (health_flags bits
// the recording cannot derive: bus state, socket drops, clock, real-time,
// log overflow, watchdog...) that the daemon put into one status set. The
// daemon writes one per status set, in order; replay takes the n-th record
// for the n-th set (OutputStage), so its status frames are bit-identical.
//
// Lines starting with '#' and blank lines are ignored. Fields are separated by
// spaces or tabs.
#pragma once

#include <cstddef>
#include <cstdint>
#include <iosfwd>
#include <string>
#include <string_view>
#include <vector>

#include "qfusion/hal/events.hpp"

namespace qfusion::protocol {

enum class EdgeType : std::uint8_t { Rising = 0, Falling = 1, Health = 2 };

struct GpioEdge {
  hal::TimeNs t = 0;                 // CLOCK_MONOTONIC ns
  std::uint32_t seq = 0;             // trigger seq (see EventAssembler::process_edge); Health: the flags
  std::uint32_t line = 0;            // line offset
  EdgeType type = EdgeType::Rising;
  hal::TimeSource src = hal::TimeSource::Kernel;
  char chip[32] = {};                // NUL-terminated chip name / label
  bool has_frames_before = false;
  std::uint64_t frames_before = 0;
};

void set_chip(GpioEdge& e, const char* chip);

// A health record for the edge log (type Health, seq = flags).
GpioEdge health_record(hal::TimeNs t, std::uint16_t env_flags, std::uint64_t frames_before);

// Writes one line (with '\n') into buf, NUL-terminated; returns its length
// without the NUL, or -1 if it does not fit. Allocation-free.
int format_edge_line(char* buf, std::size_t n, const GpioEdge& e);

inline constexpr const char* kEdgeLogHeader =
    "# qfusion-gpio-edges v1\n# t_mono_ns chip line edge seq frames_before\n";

struct EdgeParseResult {
  bool ok = false;
  bool skip = false;       // comment or blank line
  std::string error;       // why not ok
};

// Parses one line (without the trailing newline). Never throws on bad input.
EdgeParseResult parse_edge_line(std::string_view line, GpioEdge& out);

struct EdgeLog {
  std::vector<GpioEdge> edges;
  std::vector<std::string> errors;  // "line N: reason"
};

// Reads a whole log; bad lines are reported with their line number and skipped.
EdgeLog read_edge_log(std::istream& in);
bool read_edge_log_file(const std::string& path, EdgeLog& out, std::string& error);

}  // namespace qfusion::protocol
