// candump log reader / writer (can-utils formats, see candump.hpp).
#include "qfusion/protocol/candump.hpp"

#include "line_log_reader.hpp"
#include "log_text.hpp"

#include <cstdio>
#include <cstring>
#include <fstream>
#include <istream>

namespace qfusion::protocol {
namespace {

using log_text::is_space;
using log_text::next_token;
using log_text::printable;

constexpr char kHex[] = "0123456789ABCDEF";

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
  while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
  return s;
}

CandumpParseResult fail(std::string msg) {
  CandumpParseResult r;
  r.error = std::move(msg);
  return r;
}

// "(sec.frac)" -> ns. Up to 9 fractional digits.
bool parse_stamp(std::string_view tok, hal::TimeNs& t, std::string& err) {
  if (tok.size() < 3 || tok.front() != '(' || tok.back() != ')') {
    err = "timestamp must look like (seconds.fraction), got '" + printable(tok) + "'";
    return false;
  }
  tok = tok.substr(1, tok.size() - 2);
  const std::size_t dot = tok.find('.');
  if (dot == std::string_view::npos || dot == 0 || dot + 1 >= tok.size()) {
    err = "timestamp needs seconds, '.', and 1-9 fractional digits";
    return false;
  }
  const std::string_view sec = tok.substr(0, dot);
  const std::string_view frac = tok.substr(dot + 1);
  if (sec.size() > 10 || frac.size() > 9) {
    err = "timestamp out of range (at most 10 second digits and 9 fractional digits)";
    return false;
  }
  std::int64_t s = 0;
  for (char c : sec) {
    if (c < '0' || c > '9') {
      err = "timestamp seconds are not decimal digits";
      return false;
    }
    s = s * 10 + (c - '0');
  }
  std::int64_t f = 0;
  for (char c : frac) {
    if (c < '0' || c > '9') {
      err = "timestamp fraction is not decimal digits";
      return false;
    }
    f = f * 10 + (c - '0');
  }
  for (std::size_t i = frac.size(); i < 9; ++i) f *= 10;
  if (s > 9'223'372'035) {
    err = "timestamp out of range";
    return false;
  }
  t = s * 1'000'000'000 + f;
  return true;
}

// Hex id, 3 digits (standard) or 8 digits (extended / error frame).
bool parse_id(std::string_view tok, std::uint32_t& id, std::string& err) {
  if (tok.size() != 3 && tok.size() != 8) {
    err = "CAN id must have 3 (11-bit) or 8 (29-bit) hex digits, got '" + printable(tok) + "'";
    return false;
  }
  std::uint32_t v = 0;
  for (char c : tok) {
    const int h = hex_value(c);
    if (h < 0) {
      err = "CAN id is not hexadecimal: '" + printable(tok) + "'";
      return false;
    }
    v = (v << 4) | static_cast<std::uint32_t>(h);
  }
  if (tok.size() == 3) {
    if (v > kCanSffMask) {
      err = "11-bit CAN id above 0x7FF: '" + printable(tok) + "'";
      return false;
    }
    id = v;
  } else if ((v & kCanErrFlag) != 0) {
    if ((v & ~(kCanErrFlag | kCanEffMask)) != 0) {
      err = "error-frame id has invalid bits: '" + printable(tok) + "'";
      return false;
    }
    id = v;  // error frame: kCanErrFlag | error class
  } else {
    if (v > kCanEffMask) {
      err = "29-bit CAN id above 0x1FFFFFFF: '" + printable(tok) + "'";
      return false;
    }
    id = v | kCanEffFlag;
  }
  return true;
}

bool parse_iface(std::string_view tok, CandumpRecord& out, std::string& err) {
  if (tok.empty() || tok.size() >= sizeof out.iface) {
    err = "interface name must be 1-15 characters, got '" + printable(tok) + "'";
    return false;
  }
  for (char c : tok) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x21 || u > 0x7E || c == '#' || c == '(' || c == ')') {
      err = "interface name has an invalid character: '" + printable(tok) + "'";
      return false;
    }
  }
  std::memcpy(out.iface, tok.data(), tok.size());
  out.iface[tok.size()] = '\0';
  return true;
}

// Hex data bytes (at most max_len; '.' separators skipped) into f. Classic
// frames may end in "_X" (a raw DLC 9..F of an 8-byte frame); an FD frame's
// byte count must be an FD length.
bool parse_data(std::string_view data, std::size_t max_len, std::string_view all, CanFrame& f, std::string& err) {
  const bool fd = max_len > kCanMaxLen;
  std::size_t n = 0;
  while (!data.empty() && data.front() != '_') {
    if (data.front() == '.') {
      data.remove_prefix(1);
      continue;
    }
    if (data.size() < 2) {
      err = "odd number of hex digits in the data";
      return false;
    }
    const int hi = hex_value(data[0]);
    const int lo = hex_value(data[1]);
    if (hi < 0 || lo < 0) {
      err = "data is not hexadecimal: '" + printable(all) + "'";
      return false;
    }
    if (n == max_len) {
      err = fd ? "more than 64 data bytes (CAN FD)" : "more than 8 data bytes (classic CAN)";
      return false;
    }
    f.data[n++] = static_cast<std::uint8_t>((hi << 4) | lo);
    data.remove_prefix(2);
  }
  if (!data.empty()) {  // "_X": raw DLC 9..F of an 8-byte frame (len8_dlc)
    if (fd || n != 8 || data.size() != 2 || hex_value(data[1]) < 9) {
      err = "invalid '_' DLC suffix (only _9.._F after 8 data bytes of a classic frame)";
      return false;
    }
  }
  if (fd && !is_fd_length(n)) {
    err = "CAN FD frame with " + std::to_string(n) + " data bytes (an FD length is 0-8, 12, 16, 20, 24, 32, 48 or 64)";
    return false;
  }
  f.dlc = static_cast<std::uint8_t>(n);
  return true;
}

// "ID#DATA", "ID#R[len]", "ID##<flags><DATA>" (CAN FD: one hex digit of
// canfd_frame flags, then 0..64 data bytes; '.' separators allowed).
bool parse_compact(std::string_view tok, CanFrame& f, std::string& err) {
  const std::size_t hash = tok.find('#');
  if (!parse_id(tok.substr(0, hash), f.id, err)) return false;
  std::string_view data = tok.substr(hash + 1);
  if (!data.empty() && data.front() == '#') {
    data.remove_prefix(1);
    const int fl = data.empty() ? -1 : hex_value(data.front());
    if (fl < 0) {
      err = "CAN FD frame ('##') needs one hex digit of flags after '##'";
      return false;
    }
    if ((fl & ~(kCanFdBrs | kCanFdEsi | kCanFdFdf)) != 0) {
      err = "CAN FD flags digit has an unknown bit (known: 1 BRS, 2 ESI, 4 FDF)";
      return false;
    }
    if ((f.id & (kCanRtrFlag | kCanErrFlag)) != 0) {
      err = "CAN FD frame with an error-frame id";
      return false;
    }
    data.remove_prefix(1);
    f.flags = static_cast<std::uint8_t>(fl | kCanFdFdf);
    return parse_data(data, kCanFdMaxLen, tok.substr(hash + 1), f, err);
  }
  if (!data.empty() && (data.front() == 'R' || data.front() == 'r')) {
    f.id |= kCanRtrFlag;
    data.remove_prefix(1);
    f.dlc = 0;
    if (!data.empty()) {
      if (data.size() != 1 || data[0] < '0' || data[0] > '8') {
        err = "remote frame length must be one digit 0-8";
        return false;
      }
      f.dlc = static_cast<std::uint8_t>(data[0] - '0');
    }
    return true;
  }
  return parse_data(data, kCanMaxLen, tok.substr(hash + 1), f, err);
}

}  // namespace

int format_candump_line(char* buf, std::size_t n, hal::TimeNs t, const char* iface, const CanFrame& f) {
  const bool fd = is_fd(f);
  if (buf == nullptr || n == 0 || t < 0 || f.dlc > (fd ? kCanFdMaxLen : kCanMaxLen)) return -1;
  if (fd && ((f.id & (kCanRtrFlag | kCanErrFlag)) != 0 || !is_fd_length(f.dlc))) return -1;
  const std::int64_t sec = t / 1'000'000'000;
  const std::int64_t usec = (t % 1'000'000'000) / 1000;
  int len = std::snprintf(buf, n, "(%lld.%06lld) %s ", static_cast<long long>(sec), static_cast<long long>(usec),
                          iface != nullptr ? iface : "can0");
  if (len < 0 || static_cast<std::size_t>(len) >= n) return -1;
  auto pos = static_cast<std::size_t>(len);
  char tmp[8 + 3 + 2 * kCanFdMaxLen + 1];
  std::size_t k = 0;
  auto put_hex = [&](std::uint32_t v, int digits) {
    for (int d = digits - 1; d >= 0; --d) {
      if (k < sizeof tmp) tmp[k++] = kHex[(v >> (4 * d)) & 0xFu];
    }
  };
  if ((f.id & kCanErrFlag) != 0) {
    put_hex(f.id & (kCanErrFlag | kCanEffMask), 8);
  } else if ((f.id & kCanEffFlag) != 0) {
    put_hex(f.id & kCanEffMask, 8);
  } else {
    put_hex(f.id & kCanSffMask, 3);
  }
  tmp[k++] = '#';
  if (fd) {
    // can-utils: '##', the flags digit (BRS, ESI; FDF is implied), the data.
    tmp[k++] = '#';
    tmp[k++] = kHex[f.flags & (kCanFdBrs | kCanFdEsi)];
    for (int i = 0; i < f.dlc; ++i) put_hex(f.data[i], 2);
  } else if ((f.id & kCanRtrFlag) != 0) {
    tmp[k++] = 'R';
    if (f.dlc > 0) tmp[k++] = static_cast<char>('0' + f.dlc);
  } else {
    const int nbytes = f.dlc < 8 ? f.dlc : 8;
    for (int i = 0; i < nbytes; ++i) put_hex(f.data[i], 2);
  }
  tmp[k++] = '\n';
  if (pos + k + 1 > n) return -1;
  std::memcpy(buf + pos, tmp, k);
  pos += k;
  buf[pos] = '\0';
  return static_cast<int>(pos);
}

CandumpParseResult parse_candump_line(std::string_view line, CandumpRecord& out) {
  line = trim(line);
  if (line.empty() || line.front() == '#') {
    CandumpParseResult r;
    r.skip = true;
    return r;
  }
  CandumpRecord rec{};
  std::string err;
  std::string_view rest = line;
  std::string_view tok = next_token(rest);
  if (tok.front() == '(') {
    if (!parse_stamp(tok, rec.t, err)) return fail(err);
    rec.has_time = true;
    tok = next_token(rest);
  }
  if (tok.empty()) return fail("missing interface name");
  if (!parse_iface(tok, rec, err)) return fail(err);
  tok = next_token(rest);
  if (tok.empty()) return fail("missing frame after the interface name");

  if (tok.find('#') != std::string_view::npos) {
    if (!parse_compact(tok, rec.frame, err)) return fail(err);
    // Trailing direction/flag tokens written by newer can-utils ("R", "T").
    for (std::string_view t2 = next_token(rest); !t2.empty(); t2 = next_token(rest)) {
      if (!(t2.size() == 1 && (t2[0] == 'R' || t2[0] == 'T'))) {
        return fail("unexpected text after the frame: '" + printable(t2) + "'");
      }
    }
  } else {
    // candump default format: ID  [len]  XX XX ... | remote request ['ascii']
    if (!parse_id(tok, rec.frame.id, err)) return fail(err);
    std::string_view lt = next_token(rest);
    if (lt.size() != 3 || lt[0] != '[' || lt[2] != ']' || lt[1] < '0' || lt[1] > '8') {
      return fail("expected '[len]' with len 0-8 after the id, got '" + printable(lt) + "'");
    }
    rec.frame.dlc = static_cast<std::uint8_t>(lt[1] - '0');
    std::string_view save = rest;
    std::string_view t2 = next_token(rest);
    if (t2 == "remote") {
      if (next_token(rest) != "request") return fail("expected 'remote request'");
      rec.frame.id |= kCanRtrFlag;
    } else {
      rest = save;
      for (int i = 0; i < rec.frame.dlc; ++i) {
        const std::string_view b = next_token(rest);
        if (b.size() != 2 || hex_value(b[0]) < 0 || hex_value(b[1]) < 0) {
          return fail("data byte " + std::to_string(i) + " is not two hex digits: '" + printable(b) + "'");
        }
        rec.frame.data[i] = static_cast<std::uint8_t>((hex_value(b[0]) << 4) | hex_value(b[1]));
      }
    }
    const std::string_view tail = trim(rest);
    if (!tail.empty() && !(tail.size() >= 2 && tail.front() == '\'' && tail.back() == '\'')) {
      return fail("unexpected text after the data: '" + printable(tail) + "'");
    }
  }
  out = rec;
  CandumpParseResult r;
  r.ok = true;
  return r;
}

CandumpLog read_candump(std::istream& in) {
  CandumpLog log;
  detail::read_log_lines<CandumpRecord>(in, parse_candump_line, log.records, log.errors);
  return log;
}

bool read_candump_file(const std::string& path, CandumpLog& out, std::string& error) {
  return detail::read_log_file(path, "candump log", read_candump, out, error);
}

}  // namespace qfusion::protocol
