// GPIO edge log reader / writer (format in gpio_log.hpp).
#include "qfusion/protocol/gpio_log.hpp"

#include "line_log_reader.hpp"
#include "log_text.hpp"

#include <cstdio>
#include <cstring>
#include <fstream>
#include <istream>

namespace qfusion::protocol {
namespace {

using log_text::next_token;
using log_text::printable;

// Unsigned decimal up to `max`.
bool parse_u64(std::string_view tok, std::uint64_t max, std::uint64_t& v) {
  if (tok.empty() || tok.size() > 20) return false;
  std::uint64_t x = 0;
  for (char c : tok) {
    if (c < '0' || c > '9') return false;
    const auto d = static_cast<std::uint64_t>(c - '0');
    if (x > (max - d) / 10) return false;
    x = x * 10 + d;
  }
  v = x;
  return true;
}

EdgeParseResult fail(std::string msg) {
  EdgeParseResult r;
  r.error = std::move(msg);
  return r;
}

}  // namespace

void set_chip(GpioEdge& e, const char* chip) {
  std::size_t n = chip != nullptr ? std::strlen(chip) : 0;
  if (n >= sizeof e.chip) n = sizeof e.chip - 1;
  if (n > 0) std::memcpy(e.chip, chip, n);
  e.chip[n] = '\0';
}

GpioEdge health_record(hal::TimeNs t, std::uint16_t env_flags, std::uint64_t frames_before) {
  GpioEdge e{};
  e.t = t;
  e.type = EdgeType::Health;
  e.seq = env_flags;
  e.has_frames_before = true;
  e.frames_before = frames_before;
  return e;
}

int format_edge_line(char* buf, std::size_t n, const GpioEdge& e) {
  if (buf == nullptr || n == 0 || e.t < 0) return -1;
  const char* chip = e.chip[0] != '\0' ? e.chip : "-";
  const char* type = e.type == EdgeType::Rising ? "rising" : (e.type == EdgeType::Falling ? "falling" : "health");
  int len = 0;
  if (e.has_frames_before) {
    len = std::snprintf(buf, n, "%lld %s %u %s %u %llu\n", static_cast<long long>(e.t), chip, e.line, type, e.seq,
                        static_cast<unsigned long long>(e.frames_before));
  } else {
    len = std::snprintf(buf, n, "%lld %s %u %s %u\n", static_cast<long long>(e.t), chip, e.line, type, e.seq);
  }
  if (len < 0 || static_cast<std::size_t>(len) >= n) return -1;
  return len;
}

EdgeParseResult parse_edge_line(std::string_view line, GpioEdge& out) {
  std::string_view rest = line;
  const std::string_view t_tok = next_token(rest);
  if (t_tok.empty() || t_tok.front() == '#') {
    EdgeParseResult r;
    r.skip = true;
    return r;
  }
  GpioEdge e{};
  std::uint64_t v = 0;
  if (!parse_u64(t_tok, static_cast<std::uint64_t>(INT64_MAX), v)) {
    return fail("t_mono_ns must be a non-negative decimal integer (ns), got '" + printable(t_tok) + "'");
  }
  e.t = static_cast<hal::TimeNs>(v);
  const std::string_view chip = next_token(rest);
  if (chip.empty()) return fail("missing chip");
  if (chip.size() >= sizeof e.chip) return fail("chip name longer than 31 characters");
  for (char c : chip) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x21 || u > 0x7E) return fail("chip name has a non-printable character");
  }
  std::memcpy(e.chip, chip.data(), chip.size());
  const std::string_view line_tok = next_token(rest);
  if (!parse_u64(line_tok, 0xFFFFFFFFu, v)) {
    return fail("line must be a decimal line offset, got '" + printable(line_tok) + "'");
  }
  e.line = static_cast<std::uint32_t>(v);
  const std::string_view type = next_token(rest);
  if (type == "rising") {
    e.type = EdgeType::Rising;
  } else if (type == "falling") {
    e.type = EdgeType::Falling;
  } else if (type == "health") {
    e.type = EdgeType::Health;
  } else {
    return fail("edge must be 'rising', 'falling' or 'health', got '" + printable(type) + "'");
  }
  const std::string_view seq_tok = next_token(rest);
  if (!parse_u64(seq_tok, 0xFFFFFFFFu, v)) {
    return fail("seq must be a decimal integer below 2^32, got '" + printable(seq_tok) + "'");
  }
  e.seq = static_cast<std::uint32_t>(v);
  if (e.type == EdgeType::Health && v > 0xFFFFu) return fail("health flags must be below 65536");
  const std::string_view fb = next_token(rest);
  if (!fb.empty()) {
    if (!parse_u64(fb, UINT64_MAX, v)) {
      return fail("frames_before must be a decimal integer, got '" + printable(fb) + "'");
    }
    e.has_frames_before = true;
    e.frames_before = v;
  }
  const std::string_view extra = next_token(rest);
  if (!extra.empty()) return fail("unexpected text after the last field: '" + printable(extra) + "'");
  out = e;
  EdgeParseResult r;
  r.ok = true;
  return r;
}

EdgeLog read_edge_log(std::istream& in) {
  EdgeLog log;
  detail::read_log_lines<GpioEdge>(in, parse_edge_line, log.edges, log.errors);
  return log;
}

bool read_edge_log_file(const std::string& path, EdgeLog& out, std::string& error) {
  return detail::read_log_file(path, "GPIO edge log", read_edge_log, out, error);
}

}  // namespace qfusion::protocol
