// The TOML reader under the daemon's configuration: reads one table key by
// key, reports wrong types and values out of range under the dotted key,
// and refuses the keys nobody read. Internal to platform/config.
#pragma once

#include <cstdint>
#include <initializer_list>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include <toml++/toml.h>

#include "qfusion/core/names.hpp"

namespace qfusion::config::detail {

std::string fmt_num(double v);             // a value in a message (10 digits)
const char* type_name(const toml::node& n);  // "a string", "an integer", ...
std::string line_of(const toml::node& n);    // " (line N)" or ""

// The allowed names in words: "a", "b" or "c" (also read: "old").
template <class E>
std::string names_rule() {
  const auto names = core::EnumNames<E>::names;
  std::string r;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (i > 0) r += i + 1 == names.size() ? " or " : ", ";
    r += std::string("\"") + names[i].name + "\"";
  }
  const auto aliases = core::EnumNames<E>::aliases;
  for (std::size_t i = 0; i < aliases.size(); ++i) {
    r += std::string(i == 0 ? " (also read: " : ", ") + "\"" + aliases[i].name + "\" for \"" +
         core::name_of(aliases[i].value) + "\"";
  }
  if (!aliases.empty()) r += ")";
  return r;
}

// Reads one table, remembering which keys were used so the rest can be
// refused as unknown.
class Reader {
 public:
  Reader(const toml::table* t, std::string prefix, std::vector<std::string>& errors)
      : t_(t), prefix_(std::move(prefix)), errors_(errors) {}

  std::string key(std::string_view k) const { return prefix_.empty() ? std::string(k) : prefix_ + "." + std::string(k); }

  void error(std::string_view k, const std::string& msg) { errors_.push_back(key(k) + ": " + msg); }

  const toml::node* get(std::string_view k) {
    used_.insert(std::string(k));
    if (t_ == nullptr) return nullptr;
    return t_->get(k);
  }

  bool has(std::string_view k) const { return t_ != nullptr && t_->contains(k); }

  Reader sub(std::string_view k) {
    const toml::node* n = get(k);
    if (n == nullptr) return Reader(nullptr, key(k), errors_);
    if (!n->is_table()) {
      error(k, std::string("must be a table, got ") + type_name(*n) + line_of(*n));
      return Reader(nullptr, key(k), errors_);
    }
    return Reader(n->as_table(), key(k), errors_);
  }

  // Number in [lo, hi] (open ends when lo_open / hi_open). Integers accepted.
  void number(std::string_view k, double& out, double lo, double hi, const char* rule, bool lo_open = false,
              bool hi_open = false) {
    const toml::node* n = get(k);
    if (n == nullptr) return;
    double v = 0.0;
    if (auto i = n->as_integer()) {
      v = static_cast<double>(i->get());
    } else if (auto f = n->as_floating_point()) {
      v = f->get();
    } else {
      error(k, std::string("must be a number (") + rule + "), got " + type_name(*n) + line_of(*n));
      return;
    }
    const bool ok = std::isfinite(v) && (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
    if (!ok) {
      errors_.push_back(key(k) + " = " + fmt_num(v) + ": must be " + rule + line_of(*n));
      return;
    }
    out = v;
  }

  void integer(std::string_view k, std::int64_t& out, std::int64_t lo, std::int64_t hi, const char* rule) {
    const toml::node* n = get(k);
    if (n == nullptr) return;
    auto i = n->as_integer();
    if (!i) {
      error(k, std::string("must be an integer (") + rule + "), got " + type_name(*n) + line_of(*n));
      return;
    }
    const std::int64_t v = i->get();
    if (v < lo || v > hi) {
      errors_.push_back(key(k) + " = " + std::to_string(v) + ": must be " + rule + line_of(*n));
      return;
    }
    out = v;
  }

  void integer(std::string_view k, int& out, int lo, int hi, const char* rule) {
    std::int64_t v = out;
    integer(k, v, lo, hi, rule);
    out = static_cast<int>(v);
  }

  void boolean(std::string_view k, bool& out) {
    const toml::node* n = get(k);
    if (n == nullptr) return;
    auto b = n->as_boolean();
    if (!b) {
      error(k, std::string("must be true or false, got ") + type_name(*n) + line_of(*n));
      return;
    }
    out = b->get();
  }

  // String; max_len 0 = any length; allow_empty.
  bool string(std::string_view k, std::string& out, std::size_t max_len, bool allow_empty, const char* rule) {
    const toml::node* n = get(k);
    if (n == nullptr) return false;
    auto s = n->as_string();
    if (!s) {
      error(k, std::string("must be a string (") + rule + "), got " + type_name(*n) + line_of(*n));
      return false;
    }
    const std::string& v = s->get();
    if ((!allow_empty && v.empty()) || (max_len > 0 && v.size() > max_len)) {
      errors_.push_back(key(k) + " = \"" + v + "\": must be " + rule + line_of(*n));
      return false;
    }
    out = v;
    return true;
  }

  // One of `names`; returns the index or -1.
  int choice(std::string_view k, std::initializer_list<const char*> names, const char* rule) {
    const toml::node* n = get(k);
    if (n == nullptr) return -1;
    auto s = n->as_string();
    if (!s) {
      error(k, std::string("must be a string: ") + rule + ", got " + type_name(*n) + line_of(*n));
      return -1;
    }
    int i = 0;
    for (const char* name : names) {
      if (s->get() == name) return i;
      ++i;
    }
    errors_.push_back(key(k) + " = \"" + s->get() + "\": must be " + rule + line_of(*n));
    return -1;
  }

  // One of E's names (core/names.hpp), or an older alias of one.
  template <class E>
  std::optional<E> name(std::string_view k) {
    const toml::node* n = get(k);
    if (n == nullptr) return std::nullopt;
    const std::string rule = names_rule<E>();
    auto s = n->as_string();
    if (!s) {
      error(k, "must be a string: " + rule + ", got " + type_name(*n) + line_of(*n));
      return std::nullopt;
    }
    if (const std::optional<E> v = core::from_name_or_alias<E>(s->get())) return v;
    errors_.push_back(key(k) + " = \"" + s->get() + "\": must be " + rule + line_of(*n));
    return std::nullopt;
  }

  // Refuses every key not read.
  void finish() {
    if (t_ == nullptr) return;
    for (const auto& [k, v] : *t_) {
      if (used_.count(std::string(k.str())) == 0) {
        std::string known;
        for (const auto& u : used_) known += (known.empty() ? "" : ", ") + u;
        errors_.push_back("unknown key '" + key(k.str()) + "'" + line_of(v) + " (known here: " + known + ")");
      }
    }
  }

  const toml::table* table() const { return t_; }

 private:
  const toml::table* t_;
  std::string prefix_;
  std::vector<std::string>& errors_;
  std::set<std::string> used_;
};

}  // namespace qfusion::config::detail
