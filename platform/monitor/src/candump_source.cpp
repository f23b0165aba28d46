#include "qfusion/monitor/candump_source.hpp"

namespace qfusion::monitor {

bool CandumpSource::open(const std::string& path, std::string& error) {
  in_.open(path);
  if (!in_) {
    error = "cannot open " + path;
    return false;
  }
  return true;
}

bool CandumpSource::next(protocol::CandumpRecord& out) {
  while (std::getline(in_, line_)) {
    ++line_no_;
    protocol::CandumpRecord r{};
    const auto res = protocol::parse_candump_line(line_, r);
    if (res.skip) continue;
    if (!res.ok || !r.has_time) {
      // Unstamped lines cannot be paced: counted with the unparsable ones.
      if (bad_lines_++ == 0) first_error_ = "line " + std::to_string(line_no_) + ": " + (res.ok ? "no timestamp" : res.error);
      continue;
    }
    out = r;
    return true;
  }
  return false;
}

}  // namespace qfusion::monitor
