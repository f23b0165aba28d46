// A candump log read a record at a time (no whole-file load: a day's log is
// GiBs). Lines that do not parse are counted and skipped, never fatal.
#pragma once

#include <cstdint>
#include <fstream>
#include <string>

#include "qfusion/protocol/candump.hpp"

namespace qfusion::monitor {

class CandumpSource {
 public:
  bool open(const std::string& path, std::string& error);
  // The next stamped record; false at the end of the log.
  bool next(protocol::CandumpRecord& out);
  std::uint64_t bad_lines() const { return bad_lines_; }
  const std::string& first_error() const { return first_error_; }

 private:
  std::ifstream in_;
  std::string line_;
  std::uint64_t line_no_ = 0;
  std::uint64_t bad_lines_ = 0;
  std::string first_error_;
};

}  // namespace qfusion::monitor
