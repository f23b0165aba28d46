// Fuzz target: the qfusiond configuration parser (daemon_config.hpp).
//
// Input: arbitrary text handed to parse_config as TOML. Checked: nothing
// escapes (toml++ throws toml::parse_error on bad syntax; parse_config must
// catch it and report it; an escaping exception terminates and is a crash);
// a refusal carries at least one message and leaves the output untouched;
// an accepted configuration passes core::validate, has distinct frame ids
// and finite numbers in the documented ranges.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz_check.hpp"
#include "qfusion/config/daemon_config.hpp"

namespace {

using namespace qfusion;

void check_accepted(const config::DaemonConfig& c) {
  QF_FUZZ_CHECK(core::validate(c.engine).ok, "accepted an engine configuration core::validate refuses");
  const protocol::FrameIds& f = c.can.ids;
  QF_FUZZ_CHECK(f.classical != f.readout[0] && f.classical != f.fused && f.classical != f.status &&
                    f.readout[0] != f.fused && f.readout[0] != f.status && f.fused != f.status,
                "accepted duplicate frame ids");
  QF_FUZZ_CHECK(c.engine.atom.channels == 1 || f.readout[1] != f.readout[0],
                "two channels accepted with one readout id");
  QF_FUZZ_CHECK(!c.can.interface.empty() && c.can.interface.size() <= 15, "interface name length");
  QF_FUZZ_CHECK(c.gpio.chip.size() >= 1 && c.gpio.chip.size() <= 31, "gpio chip name length");
  QF_FUZZ_CHECK(c.gpio.min_cycle_s >= 0.0 && c.gpio.min_cycle_s <= 60.0, "gpio.min_cycle_s range");
  QF_FUZZ_CHECK(c.gpio.cycle_s >= 0.0 && c.gpio.cycle_s <= 3600.0, "gpio.cycle_s range");
  QF_FUZZ_CHECK(c.gpio.missing_factor > 1.0 && c.gpio.missing_factor <= 10.0, "gpio.missing_factor range");
  QF_FUZZ_CHECK(c.gpio.cycle_s == 0.0 || c.gpio.min_cycle_s < c.gpio.cycle_s, "gpio.min_cycle_s >= cycle_s");
  QF_FUZZ_CHECK(c.loop.hold_s >= 0.0 && c.loop.hold_s <= 1.0, "loop.hold_s range");
  QF_FUZZ_CHECK(c.loop.tick_s >= 0.01 && c.loop.tick_s <= 60.0, "loop.tick_s range");
  QF_FUZZ_CHECK(c.loop.input_timeout_s >= 0.01 && c.loop.input_timeout_s <= 3600.0, "loop.input_timeout_s range");
  QF_FUZZ_CHECK(c.loop.duration_s >= 0.0 && c.loop.duration_s <= 1e7, "loop.duration_s range");
  QF_FUZZ_CHECK(c.realtime.sched_fifo_priority >= 0 && c.realtime.sched_fifo_priority <= 99, "priority range");
  QF_FUZZ_CHECK(c.realtime.cpu >= -1 && c.realtime.cpu <= 1023, "cpu range");
  QF_FUZZ_CHECK(std::isfinite(c.sim.duration_s) && std::isfinite(c.sim.pacing) && std::isfinite(c.sim.const_bias) &&
                    std::isfinite(c.sim.scale_factor) && std::isfinite(c.sim.truth_sigma_a),
                "non-finite sim settings");
  const protocol::TriggerConfig t = c.trigger();
  QF_FUZZ_CHECK(t.cycle_ns >= 0 && t.min_cycle_ns >= 0, "negative trigger timing");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  config::DaemonConfig out{};
  out.can.interface = "untouched";
  const config::ConfigResult r = config::parse_config(text, out, "fuzz.toml");
  if (r.ok) {
    QF_FUZZ_CHECK(r.errors.empty(), "ok with errors");
    check_accepted(out);
  } else {
    QF_FUZZ_CHECK(!r.errors.empty() && !r.message().empty(), "refused without a message");
    for (const auto& e : r.errors) QF_FUZZ_CHECK(!e.empty(), "an empty error message");
    QF_FUZZ_CHECK(out.can.interface == "untouched", "a refused configuration modified the output");
  }
  return 0;
}
