// The configuration tests' helpers: parse a text as "test.toml", expect an
// error that starts with a key, and the exact errors of a failing text.
#pragma once

#include <catch2/catch.hpp>

#include <string>
#include <vector>

#include "qfusion/config/daemon_config.hpp"

namespace qfusion::config::config_test {

inline ConfigResult parse(const std::string& text, DaemonConfig& c) { return parse_config(text, c, "test.toml"); }

// Parses `text`, expects failure, and that some error starts with `key`.
inline void expect_error(const std::string& text, const std::string& key, const std::string& also = "") {
  DaemonConfig c;
  const ConfigResult r = parse(text, c);
  INFO("config:\n" << text << "\nerrors:\n" << r.message());
  REQUIRE_FALSE(r.ok);
  bool found = false;
  for (const auto& e : r.errors) {
    if (e.rfind(key, 0) == 0 && (also.empty() || e.find(also) != std::string::npos)) found = true;
  }
  CHECK(found);
}

// The errors of `text` (which must fail), exactly.
inline std::vector<std::string> errors_of(const std::string& text) {
  DaemonConfig c;
  const ConfigResult r = parse(text, c);
  REQUIRE_FALSE(r.ok);
  return r.errors;
}

}  // namespace qfusion::config::config_test
