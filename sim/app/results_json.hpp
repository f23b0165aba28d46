// A small streaming JSON writer for the study results of qfusion-sim
// (draws, allan): objects one member per line, arrays of numbers on one line.
// Doubles are written in their shortest round-trip form; NaN and infinities
// as null (JSON has neither).
#pragma once

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

namespace qfusion::sim::app {

class ResultsJson {
 public:
  ResultsJson& begin_object() { return open('{'); }
  ResultsJson& end_object() { return close('}'); }
  ResultsJson& begin_array() { return open('['); }
  ResultsJson& end_array() { return close(']'); }

  ResultsJson& key(std::string_view k) {
    separator(false);
    quoted(k);
    out_ += ": ";
    pending_key_ = true;
    return *this;
  }

  ResultsJson& value(double x) {
    scalar_prefix();
    if (!std::isfinite(x)) {
      out_ += "null";
    } else {
      char buf[32];
      auto r = std::to_chars(buf, buf + sizeof buf, x);
      out_.append(buf, r.ptr);
    }
    return *this;
  }
  ResultsJson& value(std::uint64_t x) {
    scalar_prefix();
    out_ += std::to_string(x);
    return *this;
  }
  ResultsJson& value(std::int64_t x) {
    scalar_prefix();
    out_ += std::to_string(x);
    return *this;
  }
  ResultsJson& value(int x) { return value(static_cast<std::int64_t>(x)); }
  ResultsJson& value(unsigned x) { return value(static_cast<std::uint64_t>(x)); }
  ResultsJson& value(bool b) {
    scalar_prefix();
    out_ += b ? "true" : "false";
    return *this;
  }
  ResultsJson& value(std::string_view s) {
    scalar_prefix();
    quoted(s);
    return *this;
  }
  ResultsJson& value(const char* s) { return value(std::string_view(s)); }

  template <typename T>
  ResultsJson& field(std::string_view k, const T& v) {
    key(k);
    return value(v);
  }
  template <typename T>
  ResultsJson& array(std::string_view k, const std::vector<T>& v) {
    key(k);
    begin_array();
    for (const T& x : v) value(x);
    return end_array();
  }

  const std::string& str() const { return out_; }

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

  // Before an object member's key, or before an array element.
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

  ResultsJson& open(char c) {
    if (pending_key_) {
      pending_key_ = false;
    } else {
      separator(true);
    }
    out_ += c;
    stack_.push_back(Level{c, 0, false});
    return *this;
  }

  ResultsJson& close(char c) {
    const Level l = stack_.back();
    stack_.pop_back();
    if (l.multiline) newline();
    out_ += c;
    return *this;
  }

  void quoted(std::string_view s) {
    out_ += '"';
    for (char ch : s) {
      switch (ch) {
        case '"': out_ += "\\\""; break;
        case '\\': out_ += "\\\\"; break;
        case '\n': out_ += "\\n"; break;
        case '\t': out_ += "\\t"; break;
        default:
          if (static_cast<unsigned char>(ch) < 0x20) {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(static_cast<unsigned char>(ch)));
            out_ += buf;
          } else {
            out_ += ch;
          }
      }
    }
    out_ += '"';
  }

  std::string out_;
  std::vector<Level> stack_;
  bool pending_key_ = false;
};

}  // namespace qfusion::sim::app
