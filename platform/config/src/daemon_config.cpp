// TOML -> DaemonConfig with key-by-key validation (see daemon_config.hpp):
// the document, the order of the sections and the checks across them.
#include "qfusion/config/daemon_config.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "qfusion/protocol/nav_codec.hpp"
#include "sections.hpp"

namespace qfusion::config {

using namespace detail;  // the reader and the sections (sections.hpp)

const char* to_string(Backend b) { return core::name_of(b); }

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
    read_engine(e, c.engine, c.datasheet);
  }
  const int b = top.choice("backend", {kBackendNames[0].name, kBackendNames[1].name, "auto"},
                           "\"linux\", \"sim\" or \"auto\" (linux when can.interface is set, else sim)");
  const bool can_interface_given = root["can"]["interface"].node() != nullptr;
  const bool can_fd_given = root["can"]["fd"].node() != nullptr;
  if (b == 0 || b == 1) {
    c.backend = kBackendNames[b].value;
  } else {
    c.backend = can_interface_given ? Backend::Linux : Backend::Sim;
  }
  {
    Reader r = top.sub("can");
    read_can(r, c.can, errors);
  }
  // Above 1 kHz one classic frame per sample plus the fused output no longer
  // fit a 1 Mbit/s bus with margin (docs/deploy.md): FD unless said otherwise.
  if (!can_fd_given) c.can.fd = c.engine.classical.rate_hz > CanSettings::kFdAboveHz;
  if (!min_cycle_given) c.gpio.min_cycle_s = c.engine.timing.min_trigger_period_s;
  {
    Reader r = top.sub("gpio");
    read_gpio(r, c.gpio, errors);
  }
  read_runtime(top, c);
  read_sim(top, c, errors);
  top.finish();

  // The engine as a whole: core::validate names the field and its range.
  const core::ConfigError ce = core::validate(c.engine);
  if (!ce.ok) errors.push_back(engine_key(ce.field) + " = " + fmt_num(ce.value) + ": must be " + ce.rule);

  if (c.engine.atom.channels == 2 && root["can"]["ids"]["readout"].as_array() != nullptr &&
      root["can"]["ids"]["readout"].as_array()->size() < 2) {
    errors.push_back("can.ids.readout: engine.atom.channels = 2 needs two readout ids");
  }
  if (c.output.navigation_rate_hz > 0.0 &&
      protocol::nav_every(c.engine.classical.rate_hz, c.output.navigation_rate_hz) == 0) {
    errors.push_back("output.navigation_rate_hz = " + fmt_num(c.output.navigation_rate_hz) +
                     ": must be engine.classical.rate_hz (" + fmt_num(c.engine.classical.rate_hz) +
                     ") divided by a whole number");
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
