// candump log format (can-utils): reader and writer.
//
//   (1700000000.123456) vcan0 123#DEADBEEF        candump -l / -L (log format)
//   (1700000000.123456) vcan0 12345678#0011       29-bit id: 8 hex digits
//   (1700000000.123456) vcan0 123#R               remote frame (RTR)
//   (1700000000.123456) vcan0 101##1DEADBEEF      CAN FD: '##', one hex digit of
//                                                 flags (1 BRS, 2 ESI, 4 FDF), 0..64
//                                                 bytes (an FD length); lib.c format
//   (1700000000.123456)  vcan0  123   [4]  DE AD BE EF     candump -ta (also accepted)
//
// In a qfusion recording the timestamp field is the frame's receive time
// already mapped onto CLOCK_MONOTONIC (seconds.microseconds), NOT the
// CLOCK_REALTIME socket stamp; the engine is fed the same microsecond value,
// so replay is exact. The reader accepts 1..9 fractional digits; the writer
// writes 6, as can-utils does.
#pragma once

#include <cstddef>
#include <cstdint>
#include <iosfwd>
#include <string>
#include <string_view>
#include <vector>

#include "qfusion/hal/events.hpp"
#include "qfusion/protocol/can_codec.hpp"

namespace qfusion::protocol {

struct CandumpRecord {
  hal::TimeNs t = 0;        // ns (microsecond resolution when written by us)
  bool has_time = false;    // lines without a "(...)" stamp have none
  char iface[16] = {};      // NUL-terminated interface name (IFNAMSIZ)
  CanFrame frame{};
};

// Writes "(sec.usec) iface id#data\n" (FD: "id##<flags>data", the flags digit
// carrying BRS and ESI) into buf, NUL-terminated; returns the length without
// NUL or -1 if it does not fit (kCandumpLineMax always fits) or the frame
// cannot be written (t < 0, a length beyond the format, an FD length that is
// none). t is floored to microseconds. Allocation-free.
inline constexpr std::size_t kCandumpLineMax = 192;
int format_candump_line(char* buf, std::size_t n, hal::TimeNs t, const char* iface, const CanFrame& f);

struct CandumpParseResult {
  bool ok = false;
  bool skip = false;   // blank or comment ('#') line
  std::string error;
};

// Parses one line (no trailing newline). Never throws or crashes on garbage.
CandumpParseResult parse_candump_line(std::string_view line, CandumpRecord& out);

struct CandumpLog {
  std::vector<CandumpRecord> records;
  std::vector<std::string> errors;   // "line N: reason"
};

CandumpLog read_candump(std::istream& in);
bool read_candump_file(const std::string& path, CandumpLog& out, std::string& error);

}  // namespace qfusion::protocol
