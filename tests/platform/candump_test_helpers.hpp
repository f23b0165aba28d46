// Shared by the candump line tests: a line that must parse, and one that must
// be refused with a message and leave the record untouched.
#pragma once

#include <catch2/catch.hpp>
#include <string>

#include "qfusion/protocol/candump.hpp"

namespace qfusion::protocol::test {

inline CandumpRecord parse_ok(const std::string& line) {
  CandumpRecord r;
  const CandumpParseResult p = parse_candump_line(line, r);
  INFO(line << " -> " << p.error);
  REQUIRE(p.ok);
  return r;
}

inline std::string parse_err(const std::string& line) {
  CandumpRecord r;
  r.frame.id = 0x5A5;
  const CandumpParseResult p = parse_candump_line(line, r);
  INFO(line);
  REQUIRE_FALSE(p.ok);
  REQUIRE_FALSE(p.skip);
  REQUIRE_FALSE(p.error.empty());
  CHECK(r.frame.id == 0x5A5);  // untouched
  return p.error;
}

}  // namespace qfusion::protocol::test
