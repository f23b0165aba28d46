#include "sweep_scenario.hpp"

#include <charconv>
#include <cstdint>
#include <sstream>
#include <toml++/toml.h>

#include "qfusion/config/daemon_config.hpp"
#include "qfusion/config/sim_scenario.hpp"
#include "scenario_file.hpp"

namespace qfusion::sim::app {

struct SweepScenario::Impl {
  toml::table base;
};

namespace {

// Sets dotted `key` to `value`, typed by how it reads: an integer, a
// number, true/false, else a string. The parser then checks it is the
// right type and in range for that key.
bool set_key(toml::table& t, const std::string& key, const std::string& value, std::string& error) {
  toml::table* at = &t;
  std::size_t i = 0;
  for (;;) {
    const std::size_t dot = key.find('.', i);
    const std::string part = key.substr(i, dot == std::string::npos ? std::string::npos : dot - i);
    if (part.empty()) {
      error = cat({"'", key, "' is not a dotted TOML key"});
      return false;
    }
    if (dot == std::string::npos) {
      std::int64_t n = 0;
      double x = 0.0;
      const char* end = value.data() + value.size();
      if (auto r = std::from_chars(value.data(), end, n); r.ec == std::errc() && r.ptr == end && !value.empty()) {
        at->insert_or_assign(part, n);
      } else if (sweep_value_number(value, x)) {
        at->insert_or_assign(part, x);
      } else if (value == "true" || value == "false") {
        at->insert_or_assign(part, value == "true");
      } else {
        at->insert_or_assign(part, value);
      }
      return true;
    }
    toml::node* n = at->get(part);
    if (n == nullptr) {
      at->insert_or_assign(part, toml::table{});
      n = at->get(part);
    }
    if (!n->is_table()) {
      error = cat({"'", key, "': ", key.substr(0, dot), " is not a table"});
      return false;
    }
    at = n->as_table();
    i = dot + 1;
  }
}

// The parser's message without its " (line N)" notes: the lines are those
// of the re-serialised table, not of the user's file.
std::string without_lines(std::string m) {
  for (std::size_t i = m.find(" (line "); i != std::string::npos; i = m.find(" (line ", i)) {
    const std::size_t close = m.find(')', i);
    if (close == std::string::npos) break;
    m.erase(i, close + 1 - i);
  }
  while (!m.empty() && m.back() == '\n') m.pop_back();
  return m;
}

bool to_case(const toml::table& t, const std::string& source, CaseConfig& out, std::string& error) {
  std::ostringstream os;
  os << t;
  config::DaemonConfig cfg;
  const config::ConfigResult r = config::parse_config(os.str(), cfg, source);
  if (!r.ok) {
    error = without_lines(r.message());
    return false;
  }
  // The same case as `run` / `montecarlo --config` make of that file (its
  // truth profile, true sensor errors and the filter's model).
  ScenarioFile sf;
  sf.path = source;
  if (!scenario_from_config(cfg, ScenarioOverrides{}, sf, error)) return false;
  out = sf.scenario_case;
  return true;
}

bool split_setting(const std::string& s, std::string& key, std::string& value) {
  const std::size_t eq = s.find('=');
  if (eq == std::string::npos || eq == 0) return false;
  key = s.substr(0, eq);
  value = s.substr(eq + 1);
  return true;
}

}  // namespace

bool SweepScenario::load(const std::string& path, const std::vector<std::string>& overrides, std::string& error) {
  path_ = path;
  auto impl = std::make_shared<Impl>();
  try {
    impl->base = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    std::ostringstream o;
    o << path << ": " << e.description() << " (line " << e.source().begin.line << ")";
    error = o.str();
    return false;
  }
  for (const std::string& s : overrides) {
    std::string k, v;
    if (!split_setting(s, k, v) || !set_key(impl->base, k, v, error)) {
      if (error.empty()) error = cat({"bad setting '", s, "'"});
      return false;
    }
  }
  CaseConfig c;
  if (!to_case(impl->base, path, c, error)) return false;
  duration_s_ = c.scenario.duration_s;
  seed_ = c.scenario.seed;
  impl_ = impl;
  return true;
}

std::string SweepScenario::text() const {
  std::ostringstream os;
  os << impl_->base;
  return os.str();
}

bool SweepScenario::make_case(const SweepPlan& plan, std::size_t p, CaseConfig& out, std::string& error) const {
  toml::table t = impl_->base;
  const std::vector<std::size_t> c = plan.coords(p);
  std::string where;
  for (std::size_t i = 0; i < c.size(); ++i) {
    const std::string& v = plan.keys[i].values[c[i]];
    where = cat({where, where.empty() ? "" : ", ", plan.keys[i].key, "=", v});
    if (!set_key(t, plan.keys[i].key, v, error)) return false;
  }
  if (!to_case(t, path_, out, error)) {
    error = cat({"--vary ", where, ": ", error});
    return false;
  }
  out.name = cat({"p", std::to_string(p)});
  out.label = where;
  return true;
}

}  // namespace qfusion::sim::app
