// Text helpers shared by the candump and GPIO edge log parsers (private to
// platform/protocol): whitespace tokens and a printable excerpt of bad input
// for the error messages.
#pragma once

#include <cstddef>
#include <cstdio>
#include <string>
#include <string_view>

namespace qfusion::protocol::log_text {

inline bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v'; }

// Splits off the next whitespace-separated token.
inline std::string_view next_token(std::string_view& s) {
  while (!s.empty() && is_space(s.front())) s.remove_prefix(1);
  std::size_t i = 0;
  while (i < s.size() && !is_space(s[i])) ++i;
  std::string_view tok = s.substr(0, i);
  s.remove_prefix(i);
  return tok;
}

// At most 40 characters of s, control and non-ASCII bytes as \xNN.
inline std::string printable(std::string_view s) {
  std::string out;
  for (char c : s.substr(0, 40)) {
    const auto u = static_cast<unsigned char>(c);
    if (u >= 0x20 && u < 0x7F) {
      out.push_back(c);
    } else {
      char b[8];
      std::snprintf(b, sizeof b, "\\x%02X", u);
      out += b;
    }
  }
  if (s.size() > 40) out += "...";
  return out;
}

}  // namespace qfusion::protocol::log_text
