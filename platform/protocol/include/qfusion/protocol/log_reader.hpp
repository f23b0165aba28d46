// Streaming readers for the line-oriented logs (candump, GPIO edges): one
// record at a time from a fixed buffer, so reading a log of any length takes
// the same memory (replay of a day-long session: docs/can-protocol.md,
// "Recording"). The records
// and the "line N: reason" errors are those of read_candump / read_edge_log.
//
// A line longer than kMaxLogLine is cut there: its start is parsed (a comment
// or blank line stays skipped), anything else is the error "line N: longer
// than 4096 characters" -- no log line of ours comes near that length.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <memory>
#include <string>
#include <string_view>

#include "qfusion/protocol/candump.hpp"
#include "qfusion/protocol/gpio_log.hpp"

namespace qfusion::protocol {

inline constexpr std::size_t kMaxLogLine = 4096;

// Lines of a file, split at '\n' as std::getline does (a last line without
// one counts), through a 64 KiB buffer.
class LineReader {
 public:
  LineReader() = default;
  ~LineReader();
  LineReader(const LineReader&) = delete;
  LineReader& operator=(const LineReader&) = delete;

  // false (with error naming what and path) when the file cannot be opened.
  bool open(const std::string& path, const char* what, std::string& error);
  // The next line without its '\n' (valid until the next call); false at the
  // end of the file or after a read error (failed()). cut: the line was
  // longer than kMaxLogLine and `line` is its first kMaxLogLine bytes.
  bool next(std::string_view& line, bool& cut);
  std::uint64_t line_number() const { return line_no_; }
  bool failed() const { return failed_; }

 private:
  bool fill();                // more bytes after the unread ones; false when none came
  bool drop_rest_of_line();   // up to and including the next '\n'; false at the end

  std::FILE* f_ = nullptr;
  std::unique_ptr<char[]> buf_;
  std::size_t begin_ = 0, end_ = 0;
  bool eof_ = false, failed_ = false, dropping_ = false;
  std::uint64_t line_no_ = 0;
};

// Records of one log kind, parsed line by line; bad lines go to the error
// sink (when set) as "line N: reason" and are counted, then skipped.
template <typename Record, typename Result, Result (*Parse)(std::string_view, Record&)>
class LogReader {
 public:
  using ErrorFn = std::function<void(const std::string&)>;

  bool open(const std::string& path, const char* what, std::string& error) { return lines_.open(path, what, error); }
  void set_error_sink(ErrorFn fn) { on_error_ = std::move(fn); }

  bool next(Record& out) {
    std::string_view line;
    bool cut = false;
    while (lines_.next(line, cut)) {
      Record rec{};
      const Result r = Parse(line, rec);
      if (r.ok && !cut) {
        out = rec;
        ++records_;
        return true;
      }
      if (r.skip) continue;
      ++errors_;
      if (on_error_) {
        on_error_("line " + std::to_string(lines_.line_number()) + ": " +
                  (cut ? "longer than " + std::to_string(kMaxLogLine) + " characters" : r.error));
      }
    }
    return false;
  }

  std::uint64_t records() const { return records_; }  // returned so far
  std::uint64_t errors() const { return errors_; }    // bad lines so far
  bool failed() const { return lines_.failed(); }     // a read error ended the file early

 private:
  LineReader lines_;
  ErrorFn on_error_;
  std::uint64_t records_ = 0, errors_ = 0;
};

using CandumpReader = LogReader<CandumpRecord, CandumpParseResult, parse_candump_line>;
using EdgeLogReader = LogReader<GpioEdge, EdgeParseResult, parse_edge_line>;

}  // namespace qfusion::protocol
