// The one JSON writer of the studies' outputs (qfusion-sim montecarlo,
// draws, allan; docs/montecarlo-schema.md): a streaming writer whose
// objects hold one member per line and whose arrays of numbers stay on one
// line ("[1, 2, 3]"), indented by two spaces per level.
//   numbers  doubles in their shortest round-trip form (std::to_chars), NaN
//            and infinities as null (JSON has neither); integers in decimal
//   strings  '"' and '\' escaped, \n and \t as themselves, other control
//            characters as \u00XX; every other byte as it is (UTF-8 passes)
#pragma once

#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

namespace qfusion::sim {

// The number format of the JSON and of the studies' CSV.
inline void append_number(std::string& out, double x) {
  if (!std::isfinite(x)) {
    out += "null";
    return;
  }
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, x);
  out.append(buf, r.ptr);
}

inline void append_json_string(std::string& out, std::string_view s) {
  out += '"';
  for (const char ch : s) {
    switch (ch) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      default:
        if (static_cast<unsigned char>(ch) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(static_cast<unsigned char>(ch)));
          out += buf;
        } else {
          out += ch;
        }
    }
  }
  out += '"';
}

class JsonWriter {
 public:
  JsonWriter& begin_object() { return open('{'); }
  JsonWriter& end_object() { return close('}'); }
  JsonWriter& begin_array() { return open('['); }
  JsonWriter& end_array() { return close(']'); }

  JsonWriter& key(std::string_view k) {
    separator(false);
    append_json_string(out_, k);
    out_ += ": ";
    pending_key_ = true;
    return *this;
  }

  JsonWriter& value(double x) {
    scalar_prefix();
    append_number(out_, x);
    return *this;
  }
  JsonWriter& value(std::uint64_t x) {
    scalar_prefix();
    out_ += std::to_string(x);
    return *this;
  }
  JsonWriter& value(std::int64_t x) {
    scalar_prefix();
    out_ += std::to_string(x);
    return *this;
  }
  JsonWriter& value(int x) { return value(static_cast<std::int64_t>(x)); }
  JsonWriter& value(unsigned x) { return value(static_cast<std::uint64_t>(x)); }
  JsonWriter& value(bool b) {
    scalar_prefix();
    out_ += b ? "true" : "false";
    return *this;
  }
  JsonWriter& value(std::string_view s) {
    scalar_prefix();
    append_json_string(out_, s);
    return *this;
  }
  JsonWriter& value(const char* s) { return value(std::string_view(s)); }
  JsonWriter& value(const std::string& s) { return value(std::string_view(s)); }
  JsonWriter& null() {
    scalar_prefix();
    out_ += "null";
    return *this;
  }

  template <typename T>
  JsonWriter& field(std::string_view k, const T& v) {
    key(k);
    return value(v);
  }
  template <typename T>
  JsonWriter& array(std::string_view k, const std::vector<T>& v) {
    key(k);
    begin_array();
    for (const T& x : v) value(x);
    return end_array();
  }
  // n numbers f(0) .. f(n - 1) as one array (after a key or as an element).
  template <typename F>
  JsonWriter& number_array(std::size_t n, F f) {
    begin_array();
    for (std::size_t i = 0; i < n; ++i) value(static_cast<double>(f(i)));
    return end_array();
  }

  const std::string& str() const { return out_; }
  std::string take() { return std::move(out_); }

  // Writes the document (and a final newline); false on any I/O error.
  bool write_file(const std::string& path) const {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (f == nullptr) return false;
    bool ok = std::fwrite(out_.data(), 1, out_.size(), f) == out_.size() && std::fputc('\n', f) != EOF;
    ok = std::fclose(f) == 0 && ok;
    return ok;
  }

 private:
  struct Level {
    char kind;
    int count;
    bool multiline;
  };

  void newline() {
    out_ += '\n';
    out_.append(2 * stack_.size(), ' ');
  }

  // Before an object member's key, or before an array element: members and
  // containers go on their own lines, scalar array elements on one line.
  void separator(bool container) {
    if (stack_.empty()) return;
    Level& l = stack_.back();
    if (l.count++ > 0) out_ += ',';
    if (l.kind == '{' || container) {
      l.multiline = true;
      newline();
    } else if (l.count > 1) {
      out_ += ' ';
    }
  }

  void scalar_prefix() {
    if (pending_key_) {
      pending_key_ = false;
      return;
    }
    separator(false);
  }

  JsonWriter& open(char c) {
    if (pending_key_) {
      pending_key_ = false;
    } else {
      separator(true);
    }
    out_ += c;
    stack_.push_back(Level{c, 0, false});
    return *this;
  }

  JsonWriter& close(char c) {
    const Level l = stack_.back();
    stack_.pop_back();
    if (l.multiline) newline();
    out_ += c;
    return *this;
  }

  std::string out_;
  std::vector<Level> stack_;
  bool pending_key_ = false;
};

}  // namespace qfusion::sim
