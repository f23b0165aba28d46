#include "qfusion/protocol/log_reader.hpp"

#include <cerrno>
#include <cstring>

namespace qfusion::protocol {

namespace {
constexpr std::size_t kBufferSize = 64 * 1024;  // > kMaxLogLine: a whole line always fits
static_assert(kBufferSize > kMaxLogLine);
}  // namespace

LineReader::~LineReader() {
  if (f_ != nullptr) std::fclose(f_);
}

bool LineReader::open(const std::string& path, const char* what, std::string& error) {
  f_ = std::fopen(path.c_str(), "rb");
  if (f_ == nullptr) {
    error = std::string("cannot open ") + what + " '" + path + "': " + std::strerror(errno);
    return false;
  }
  buf_ = std::make_unique<char[]>(kBufferSize);
  return true;
}

bool LineReader::fill() {
  if (eof_ || f_ == nullptr) return false;
  if (begin_ > 0) {
    std::memmove(buf_.get(), buf_.get() + begin_, end_ - begin_);
    end_ -= begin_;
    begin_ = 0;
  }
  const std::size_t n = std::fread(buf_.get() + end_, 1, kBufferSize - end_, f_);
  end_ += n;
  if (n == 0) {
    eof_ = true;
    if (std::ferror(f_) != 0) failed_ = true;
  }
  return n > 0;
}

bool LineReader::drop_rest_of_line() {
  for (;;) {
    const std::size_t avail = end_ - begin_;
    const void* nl = avail > 0 ? std::memchr(buf_.get() + begin_, '\n', avail) : nullptr;
    if (nl != nullptr) {
      begin_ = static_cast<std::size_t>(static_cast<const char*>(nl) - buf_.get()) + 1;
      return true;
    }
    begin_ = end_ = 0;
    if (!fill()) return false;
  }
}

bool LineReader::next(std::string_view& line, bool& cut) {
  cut = false;
  if (f_ == nullptr) return false;
  if (dropping_) {
    // The previous line was cut: its start was handed out, skip the rest.
    dropping_ = false;
    begin_ += kMaxLogLine;
    if (!drop_rest_of_line()) return false;
  }
  for (;;) {
    const char* start = buf_.get() + begin_;
    const std::size_t avail = end_ - begin_;
    const void* nl = avail > 0 ? std::memchr(start, '\n', avail) : nullptr;
    const std::size_t len = nl != nullptr ? static_cast<std::size_t>(static_cast<const char*>(nl) - start) : avail;
    if (len > kMaxLogLine) break;
    if (nl != nullptr) {
      line = std::string_view(start, len);
      begin_ += len + 1;
      ++line_no_;
      return true;
    }
    if (!fill()) {
      if (avail == 0) return false;
      line = std::string_view(start, avail);  // the last line, without '\n'
      begin_ = end_;
      ++line_no_;
      return true;
    }
  }
  // Longer than kMaxLogLine: hand out its start (it stays in the buffer until
  // the next call), then drop the rest.
  cut = true;
  dropping_ = true;
  ++line_no_;
  line = std::string_view(buf_.get() + begin_, kMaxLogLine);
  return true;
}

}  // namespace qfusion::protocol
