// TOML -> DaemonConfig with key-by-key validation (see daemon_config.hpp).
#include "qfusion/config/daemon_config.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <toml++/toml.h>

namespace qfusion::config {
namespace {

std::string fmt_num(double v) {
  std::ostringstream o;
  o.precision(10);
  o << v;
  return o.str();
}

const char* type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::table: return "a table";
    case toml::node_type::array: return "an array";
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a number";
    case toml::node_type::boolean: return "a boolean";
    case toml::node_type::date: return "a date";
    case toml::node_type::time: return "a time";
    case toml::node_type::date_time: return "a date-time";
    default: return "nothing";
  }
}

std::string line_of(const toml::node& n) {
  const auto& src = n.source();
  if (src.begin.line == 0) return "";
  return " (line " + std::to_string(src.begin.line) + ")";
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

bool valid_ifname(const std::string& s) {
  if (s.empty() || s.size() > 15) return false;
  for (char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (u <= 0x20 || u >= 0x7F || c == '/' || c == ':') return false;
  }
  return true;
}

void read_engine(Reader& r, core::EngineConfig& e) {
  // preset first: the other keys override it.
  const int preset = r.choice("preset", {"qfusion", "paper"}, "\"qfusion\" (defaults) or \"paper\" (paper_config())");
  if (preset == 1) e = core::paper_config();
  int m = r.choice("mode", {"paper", "qfusion"}, "\"paper\" or \"qfusion\"");
  if (m >= 0) e.mode = m == 0 ? core::Mode::Paper : core::Mode::QFusion;
  m = r.choice("dual", {"switch", "weighted"}, "\"switch\" or \"weighted\"");
  if (m >= 0) e.dual = m == 0 ? core::DualCombine::Switch : core::DualCombine::Weighted;

  // Ranges here only catch type errors and non-finite values; core::validate
  // gives the allowed ranges (reported under the same keys).
  constexpr double kInf = 1e300;
  {
    Reader a = r.sub("atom");
    a.number("wavelength_m", e.atom.wavelength_m, -kInf, kInf, "a finite number [m]");
    a.number("half_interrogation_s", e.atom.half_interrogation_s, -kInf, kInf, "a finite number [s]");
    a.integer("channels", e.atom.channels, 1, 2, "1 or 2");
    if (const toml::node* n = a.get("phi0_rad")) {
      const toml::array* arr = n->as_array();
      if (arr == nullptr || arr->size() < 1 || arr->size() > 2) {
        a.error("phi0_rad", std::string("must be an array of 1 or 2 numbers [rad], got ") + type_name(*n) + line_of(*n));
      } else {
        for (std::size_t i = 0; i < arr->size(); ++i) {
          const toml::node& x = *arr->get(i);
          double v = 0.0;
          if (auto iv = x.as_integer()) {
            v = static_cast<double>(iv->get());
          } else if (auto fv = x.as_floating_point()) {
            v = fv->get();
          } else {
            a.error("phi0_rad", "element " + std::to_string(i) + " must be a number [rad]");
            continue;
          }
          e.atom.phi0_rad[i] = v;
        }
      }
    }
    a.number("contrast", e.atom.contrast, -kInf, kInf, "a finite number");
    a.number("offset", e.atom.offset, -kInf, kInf, "a finite number");
    a.number("atoms_nominal", e.atom.atoms_nominal, -kInf, kInf, "a finite number");
    a.finish();
  }
  {
    Reader q = r.sub("quantum");
    m = q.choice("model", {"acceleration", "projection", "detection"}, "\"acceleration\", \"projection\" or \"detection\"");
    if (m >= 0) e.quantum.model = static_cast<core::QuantumNoise>(m);
    m = q.choice("sigma_choice", {"formula", "paper"}, "\"formula\" or \"paper\"");
    if (m >= 0) e.quantum.sigma_choice = static_cast<core::SigmaChoice>(m);
    q.number("paper_sigma", e.quantum.paper_sigma, -kInf, kInf, "a finite number [m/s^2]");
    q.number("detection_sigma", e.quantum.detection_sigma, -kInf, kInf, "a finite number");
    q.finish();
  }
  {
    Reader c = r.sub("classical");
    c.number("rate_hz", e.classical.rate_hz, -kInf, kInf, "a finite number [Hz]");
    c.number("white_sigma", e.classical.white_sigma, -kInf, kInf, "a finite number [m/s^2]");
    // The CAN frame carries +-2000 m/s^2: a wider engine range could never be used.
    c.number("range", e.classical.range, 0.0, 2000.0, "> 0 and <= 2000 m/s^2 (the classical CAN frame's range)", true);
    c.number("max_gap_s", e.classical.max_gap_s, -kInf, kInf, "a finite number [s]");
    c.number("prediction_sigma", e.classical.prediction_sigma, -kInf, kInf, "a finite number [m/s^2]");
    c.number("max_jump", e.classical.max_jump, -kInf, kInf, "a finite number [m/s^2]");
    c.integer("stuck_samples", e.classical.stuck_samples, -1000000000, 1000000000, "an integer");
    c.finish();
  }
  {
    Reader f = r.sub("filter");
    f.number("const_bias_sigma0", e.filter.const_bias_sigma0, -kInf, kInf, "a finite number [m/s^2]");
    f.number("gm_sigma", e.filter.gm_sigma, -kInf, kInf, "a finite number [m/s^2]");
    f.number("gm_tau_s", e.filter.gm_tau_s, -kInf, kInf, "a finite number [s]");
    f.boolean("estimate_scale_factor", e.filter.estimate_scale_factor);
    f.number("scale_factor_sigma0", e.filter.scale_factor_sigma0, -kInf, kInf, "a finite number");
    f.number("innovation_gate_sigma", e.filter.innovation_gate_sigma, -kInf, kInf, "a finite number");
    f.number("converged_sigma", e.filter.converged_sigma, -kInf, kInf, "a finite number [m/s^2]");
    f.finish();
  }
  {
    Reader s = r.sub("resolver");
    s.number("max_p_wrong", e.resolver.max_p_wrong, -kInf, kInf, "a finite number");
    s.number("residual_sigma", e.resolver.residual_sigma, -kInf, kInf, "a finite number");
    s.number("min_slope", e.resolver.min_slope, -kInf, kInf, "a finite number");
    s.integer("paper_search_halfwidth", e.resolver.paper_search_halfwidth, -1000, 1000, "an integer");
    s.integer("reacquire_after", e.resolver.reacquire_after, -1000, 1000, "an integer");
    s.number("reacquire_range", e.resolver.reacquire_range, -kInf, kInf, "a finite number [m/s^2]");
    s.finish();
  }
  {
    Reader t = r.sub("timing");
    t.number("readout_timeout_s", e.timing.readout_timeout_s, -kInf, kInf, "a finite number [s]");
    t.number("min_trigger_period_s", e.timing.min_trigger_period_s, -kInf, kInf, "a finite number [s]");
    t.number("max_readout_latency_s", e.timing.max_readout_latency_s, -kInf, kInf, "a finite number [s]");
    t.number("aiding_timeout_s", e.timing.aiding_timeout_s, -kInf, kInf, "a finite number [s]");
    t.finish();
  }
  r.finish();
}

void read_id(Reader& r, std::string_view k, std::uint32_t& out, bool extended, std::vector<std::string>& errors) {
  const toml::node* n = r.get(k);
  if (n == nullptr) return;
  const char* rule = extended ? "0 .. 0x1FFFFFFF (29-bit id, can.ids.extended = true)"
                              : "0 .. 0x7FF (11-bit id; set can.ids.extended = true for 29-bit ids)";
  auto i = n->as_integer();
  if (!i) {
    r.error(k, std::string("must be an integer id (") + rule + "), got " + type_name(*n) + line_of(*n));
    return;
  }
  const std::int64_t v = i->get();
  if (v < 0 || v > (extended ? 0x1FFFFFFF : 0x7FF)) {
    char hex[32];
    std::snprintf(hex, sizeof hex, v < 0 ? "%lld" : "0x%llX", static_cast<long long>(v));
    errors.push_back(r.key(k) + " = " + hex + ": must be " + rule + line_of(*n));
    return;
  }
  out = static_cast<std::uint32_t>(v);
}

void read_can(Reader& r, CanSettings& c, std::vector<std::string>& errors) {
  if (r.string("interface", c.interface, 15, false, "a network interface name, 1-15 characters")) {
    if (!valid_ifname(c.interface)) {
      errors.push_back(r.key("interface") + " = \"" + c.interface +
                       "\": must be a network interface name (1-15 printable characters, no '/', ':' or spaces)");
    }
  }
  r.boolean("kernel_filter", c.kernel_filter);
  r.boolean("hw_timestamps", c.hw_timestamps);
  Reader ids = r.sub("ids");
  ids.boolean("extended", c.extended_ids);
  protocol::FrameIds f{};
  read_id(ids, "classical", f.classical, c.extended_ids, errors);
  if (const toml::node* n = ids.get("readout")) {
    const toml::array* arr = n->as_array();
    if (arr == nullptr || arr->size() < 1 || arr->size() > 2) {
      ids.error("readout", "must be an array of 1 or 2 ids (channel 0, channel 1)" + line_of(*n));
    } else {
      const std::int64_t max = c.extended_ids ? 0x1FFFFFFF : 0x7FF;
      for (std::size_t i = 0; i < arr->size(); ++i) {
        auto iv = arr->get(i)->as_integer();
        if (!iv || iv->get() < 0 || iv->get() > max) {
          ids.error("readout", "element " + std::to_string(i) + " must be an integer id 0 .. " +
                                   (c.extended_ids ? std::string("0x1FFFFFFF") : std::string("0x7FF")));
          continue;
        }
        f.readout[i] = static_cast<std::uint32_t>(iv->get());
      }
      if (arr->size() == 1) f.readout[1] = f.readout[0];  // one channel: channel 1 unreachable
      // Two equal ids would make channel 1 unreachable while the engine
      // waits for it (found by fuzz_config, docs/fuzzing.md finding 4).
      if (arr->size() == 2 && f.readout[0] == f.readout[1]) {
        ids.error("readout", "the two ids (channel 0, channel 1) must differ" + line_of(*n));
      }
    }
  }
  read_id(ids, "fused", f.fused, c.extended_ids, errors);
  read_id(ids, "status", f.status, c.extended_ids, errors);
  ids.finish();
  const bool two = f.readout[1] != f.readout[0];
  const std::uint32_t all[] = {f.classical, f.readout[0], f.fused, f.status, f.readout[1]};
  const int n = two ? 5 : 4;
  bool dup = false;
  for (int i = 0; i < n && !dup; ++i) {
    for (int j = i + 1; j < n && !dup; ++j) dup = all[i] == all[j];
  }
  if (dup) errors.push_back("can.ids: the ids must all be different (classical, readout, fused, status)");
  if (c.extended_ids) {
    f.classical |= protocol::kCanEffFlag;
    f.readout[0] |= protocol::kCanEffFlag;
    f.readout[1] |= protocol::kCanEffFlag;
    f.fused |= protocol::kCanEffFlag;
    f.status |= protocol::kCanEffFlag;
  }
  c.ids = f;
  r.finish();
}

void read_gpio(Reader& r, GpioSettings& g, std::vector<std::string>& errors) {
  r.boolean("enabled", g.enabled);
  r.string("chip", g.chip, 31, false, "a gpiochip name (gpiochip0), /dev path or label, 1-31 characters");
  if (const toml::node* n = r.get("line")) {
    if (auto i = n->as_integer()) {
      if (i->get() < 0 || i->get() > 65535) {
        errors.push_back(r.key("line") + " = " + std::to_string(i->get()) + ": must be a line offset 0 .. 65535 or a line name");
      } else {
        g.line_offset = static_cast<int>(i->get());
        g.line_name.clear();
      }
    } else if (auto s = n->as_string()) {
      if (s->get().empty() || s->get().size() > 31) {
        errors.push_back(r.key("line") + " = \"" + s->get() + "\": must be a line offset or a line name of 1-31 characters");
      } else {
        g.line_name = s->get();
      }
    } else {
      r.error("line", std::string("must be a line offset (integer) or a line name (string), got ") + type_name(*n));
    }
  }
  r.number("min_cycle_s", g.min_cycle_s, 0.0, 60.0, "0 (no glitch filter) .. 60 s");
  r.number("cycle_s", g.cycle_s, 0.0, 3600.0, "0 (no missing-trigger detection) .. 3600 s");
  r.number("missing_factor", g.missing_factor, 1.0, 10.0, "> 1 and <= 10", true);
  r.integer("resync_after", g.resync_after, 0, 32, "0 (no readout resync) .. 32 triggers");
  if (g.cycle_s > 0.0 && g.min_cycle_s >= g.cycle_s) {
    errors.push_back(r.key("min_cycle_s") + " = " + fmt_num(g.min_cycle_s) + ": must be below gpio.cycle_s (" +
                     fmt_num(g.cycle_s) + " s)");
  }
  r.finish();
}

}  // namespace

const char* to_string(Backend b) { return b == Backend::Linux ? "linux" : "sim"; }

protocol::TriggerConfig DaemonConfig::trigger() const {
  protocol::TriggerConfig t;
  t.cycle_ns = static_cast<std::int64_t>(std::llround(gpio.cycle_s * 1e9));
  t.min_cycle_ns = static_cast<std::int64_t>(std::llround(gpio.min_cycle_s * 1e9));
  t.missing_factor = gpio.missing_factor;
  t.first_seq = 0;
  // The engine's pairing window (Engine::on_readout) is the resync's time match.
  t.readout_min_ns = static_cast<std::int64_t>(std::llround(2.0 * engine.atom.half_interrogation_s * 1e9));
  t.readout_max_ns = static_cast<std::int64_t>(std::llround(engine.timing.max_readout_latency_s * 1e9));
  t.resync_after = static_cast<std::uint32_t>(gpio.resync_after);
  return t;
}

std::string ConfigResult::message() const {
  std::string s;
  for (const auto& e : errors) s += e + "\n";
  return s;
}

std::string engine_key(const char* core_field) { return std::string("engine.") + core_field; }

ConfigResult parse_config(std::string_view text, DaemonConfig& out, std::string_view source) {
  ConfigResult res;
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    res.ok = false;
    res.errors.push_back(std::string(source) + ":" + std::to_string(e.source().begin.line) + ":" +
                         std::to_string(e.source().begin.column) + ": TOML syntax error: " +
                         std::string(e.description()));
    return res;
  }

  DaemonConfig c{};
  std::vector<std::string>& errors = res.errors;
  Reader top(&root, "", errors);

  const bool min_cycle_given = root["gpio"]["min_cycle_s"].node() != nullptr;
  {
    Reader e = top.sub("engine");
    read_engine(e, c.engine);
  }
  const int b = top.choice("backend", {"linux", "sim", "auto"},
                           "\"linux\", \"sim\" or \"auto\" (linux when can.interface is set, else sim)");
  const bool can_interface_given = root["can"]["interface"].node() != nullptr;
  if (b == 0) {
    c.backend = Backend::Linux;
  } else if (b == 1) {
    c.backend = Backend::Sim;
  } else {
    c.backend = can_interface_given ? Backend::Linux : Backend::Sim;
  }
  {
    Reader r = top.sub("can");
    read_can(r, c.can, errors);
  }
  if (!min_cycle_given) c.gpio.min_cycle_s = c.engine.timing.min_trigger_period_s;
  {
    Reader r = top.sub("gpio");
    read_gpio(r, c.gpio, errors);
  }
  {
    Reader r = top.sub("loop");
    r.number("hold_s", c.loop.hold_s, 0.0, 1.0, "0 .. 1 s");
    r.number("tick_s", c.loop.tick_s, 0.01, 60.0, "0.01 .. 60 s");
    r.number("input_timeout_s", c.loop.input_timeout_s, 0.01, 3600.0, "0.01 .. 3600 s");
    r.number("duration_s", c.loop.duration_s, 0.0, 1e7, "0 (until a signal) .. 1e7 s");
    r.finish();
  }
  {
    Reader r = top.sub("realtime");
    r.integer("sched_fifo_priority", c.realtime.sched_fifo_priority, 0, 99, "0 (SCHED_OTHER) .. 99 (SCHED_FIFO priority)");
    r.integer("cpu", c.realtime.cpu, -1, 1023, "-1 (no affinity) .. 1023");
    r.boolean("mlockall", c.realtime.mlockall);
    r.integer("prefault_stack_kb", c.realtime.prefault_stack_kb, 0, 65536, "0 .. 65536 KiB");
    r.finish();
  }
  {
    Reader r = top.sub("paths");
    r.string("state_dir", c.paths.state_dir, 4096, true, "a directory path (empty: no checkpoints)");
    r.string("log_dir", c.paths.log_dir, 4096, true, "a directory path (empty: stderr)");
    r.number("checkpoint_period_s", c.paths.checkpoint_period_s, 0.01, 86400.0, "0.01 .. 86400 s");
    r.number("checkpoint_max_age_s", c.paths.checkpoint_max_age_s, 1.0, 1e9, "1 .. 1e9 s");
    r.finish();
  }
  {
    Reader r = top.sub("recording");
    r.boolean("enabled", c.recording.enabled);
    r.string("dir", c.recording.dir, 4096, false, "a non-empty directory path");
    r.boolean("outputs", c.recording.outputs);
    r.finish();
  }
  {
    Reader r = top.sub("sim");
    std::int64_t v = static_cast<std::int64_t>(c.sim.seed);
    r.integer("seed", v, 0, INT64_MAX, "an integer >= 0");
    c.sim.seed = static_cast<std::uint64_t>(v);
    v = static_cast<std::int64_t>(c.sim.run_index);
    r.integer("run_index", v, 0, INT64_MAX, "an integer >= 0");
    c.sim.run_index = static_cast<std::uint64_t>(v);
    r.number("duration_s", c.sim.duration_s, 1e-3, 1e8, "0.001 .. 1e8 s");
    r.number("pacing", c.sim.pacing, 0.0, 1000.0, "0 (as fast as possible) or a speed factor <= 1000 (1: real time)");
    r.number("shot_period_s", c.sim.shot_period_s, 1e-3, 1e6, "longer than 2 * engine.atom.half_interrogation_s, <= 1e6 s");
    r.number("trigger_offset_s", c.sim.trigger_offset_s, 0.0, 1e6, "0 .. shot_period_s - 2T s");
    r.number("readout_latency_s", c.sim.readout_latency_s, 0.0, 10.0, "0 .. 10 s");
    r.number("truth_sigma_a", c.sim.truth_sigma_a, 0.0, 1e4, "0 .. 1e4 m/s^2");
    r.number("truth_corner_hz", c.sim.truth_corner_hz, 0.0, 1e4, "> 0 and <= engine.classical.rate_hz / 20 Hz", true);
    r.number("const_bias", c.sim.const_bias, -2000.0, 2000.0, "-2000 .. 2000 m/s^2");
    r.number("scale_factor", c.sim.scale_factor, -0.5, 0.5, "-0.5 .. 0.5");
    r.finish();
    const double two_T = 2.0 * c.engine.atom.half_interrogation_s;
    if (!core::validate(c.engine).ok) {
      // engine.* is reported below; relations to it would only repeat that.
    } else if (c.sim.shot_period_s <= two_T) {
      errors.push_back("sim.shot_period_s = " + fmt_num(c.sim.shot_period_s) +
                       ": must be longer than 2 * engine.atom.half_interrogation_s");
    } else if (c.sim.trigger_offset_s > c.sim.shot_period_s - two_T) {
      errors.push_back("sim.trigger_offset_s = " + fmt_num(c.sim.trigger_offset_s) +
                       ": must be <= sim.shot_period_s - 2 * engine.atom.half_interrogation_s");
    }
    if (core::validate(c.engine).ok && c.sim.truth_corner_hz > 0.05 * c.engine.classical.rate_hz) {
      errors.push_back("sim.truth_corner_hz = " + fmt_num(c.sim.truth_corner_hz) +
                       ": must be <= engine.classical.rate_hz / 20");
    }
  }
  top.finish();

  // The engine as a whole: core::validate names the field and its range.
  const core::ConfigError ce = core::validate(c.engine);
  if (!ce.ok) errors.push_back(engine_key(ce.field) + " = " + fmt_num(ce.value) + ": must be " + ce.rule);

  if (c.engine.atom.channels == 2 && root["can"]["ids"]["readout"].as_array() != nullptr &&
      root["can"]["ids"]["readout"].as_array()->size() < 2) {
    errors.push_back("can.ids.readout: engine.atom.channels = 2 needs two readout ids");
  }
  if (c.backend == Backend::Linux && c.recording.enabled && c.recording.dir.empty()) {
    errors.push_back("recording.dir: must be set when recording.enabled = true");
  }

  res.ok = errors.empty();
  if (res.ok) out = c;
  return res;
}

ConfigResult load_config_file(const std::string& path, DaemonConfig& out) {
  // A directory opens as a stream that reads nothing: it would pass as an
  // empty file, i.e. silently give the built-in defaults.
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    ConfigResult r;
    r.ok = false;
    r.errors.push_back(path + ": is a directory, not a configuration file");
    return r;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    ConfigResult r;
    r.ok = false;
    r.errors.push_back(path + ": cannot open the configuration file");
    return r;
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_config(ss.str(), out, path);
}

}  // namespace qfusion::config
