// [gpio]: the trigger line and the assembler's trigger rule.
#include "sections.hpp"

namespace qfusion::config::detail {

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

}  // namespace qfusion::config::detail
