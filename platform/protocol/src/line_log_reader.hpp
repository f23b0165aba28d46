// One reader for the line-oriented logs (candump, GPIO edges): parse every
// line, keep the records, and report each bad line by number; skipped lines
// (comments, blanks) are neither.
#pragma once

#include <cstddef>
#include <fstream>
#include <istream>
#include <string>
#include <vector>

namespace qfusion::protocol::detail {

template <typename Record, typename Parse>
void read_log_lines(std::istream& in, Parse parse, std::vector<Record>& records,
                    std::vector<std::string>& errors) {
  std::string line;
  std::size_t n = 0;
  while (std::getline(in, line)) {
    ++n;
    Record rec{};
    const auto r = parse(line, rec);
    if (r.ok) {
      records.push_back(rec);
    } else if (!r.skip) {
      errors.push_back("line " + std::to_string(n) + ": " + r.error);
    }
  }
}

// Opens path and hands the stream to read; false with a message naming the
// log kind when the file cannot be opened.
template <typename Log, typename Read>
bool read_log_file(const std::string& path, const char* what, Read read, Log& out,
                   std::string& error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    error = std::string("cannot open ") + what + " '" + path + "'";
    return false;
  }
  out = read(in);
  return true;
}

}  // namespace qfusion::protocol::detail
