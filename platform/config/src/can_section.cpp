// [can]: the interface, its options and the frame ids.
#include <cstdio>

#include "sections.hpp"

namespace qfusion::config::detail {

namespace {

bool valid_ifname(const std::string& s) {
  if (s.empty() || s.size() > 15) return false;
  for (char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (u <= 0x20 || u >= 0x7F || c == '/' || c == ':') return false;
  }
  return true;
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

}  // namespace

void read_can(Reader& r, CanSettings& c, std::vector<std::string>& errors) {
  if (r.string("interface", c.interface, 15, false, "a network interface name, 1-15 characters")) {
    if (!valid_ifname(c.interface)) {
      errors.push_back(r.key("interface") + " = \"" + c.interface +
                       "\": must be a network interface name (1-15 printable characters, no '/', ':' or spaces)");
    }
  }
  r.boolean("kernel_filter", c.kernel_filter);
  r.boolean("hw_timestamps", c.hw_timestamps);
  r.boolean("fd", c.fd);
  r.boolean("nav_reset_enabled", c.ids.nav_reset_enabled);
  r.integer("rx_burst_frames", c.rx_burst_frames, 0, CanSettings::kMaxRxBurstFrames,
            "0 (the kernel's default receive buffer) .. 1048576 frames");
  Reader ids = r.sub("ids");
  ids.boolean("extended", c.extended_ids);
  protocol::FrameIds f{};
  f.nav_reset_enabled = c.ids.nav_reset_enabled;
  read_id(ids, "classical", f.classical, c.extended_ids, errors);
  read_id(ids, "classical_batch", f.classical_batch, c.extended_ids, errors);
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
  read_id(ids, "navigation", f.navigation, c.extended_ids, errors);
  read_id(ids, "nav_reset", f.nav_reset, c.extended_ids, errors);
  ids.finish();
  const bool two = f.readout[1] != f.readout[0];
  const std::uint32_t all[] = {f.classical, f.classical_batch, f.readout[0], f.fused,
                               f.status,    f.navigation,      f.nav_reset,  f.readout[1]};
  const int n = two ? 8 : 7;
  bool dup = false;
  for (int i = 0; i < n && !dup; ++i) {
    for (int j = i + 1; j < n && !dup; ++j) dup = all[i] == all[j];
  }
  if (dup) errors.push_back("can.ids: the ids must all be different (classical, classical_batch, readout, fused, status, navigation, nav_reset)");
  if (c.extended_ids) {
    f.classical |= protocol::kCanEffFlag;
    f.classical_batch |= protocol::kCanEffFlag;
    f.readout[0] |= protocol::kCanEffFlag;
    f.readout[1] |= protocol::kCanEffFlag;
    f.fused |= protocol::kCanEffFlag;
    f.status |= protocol::kCanEffFlag;
    f.navigation |= protocol::kCanEffFlag;
    f.nav_reset |= protocol::kCanEffFlag;
  }
  c.ids = f;
  r.finish();
}

}  // namespace qfusion::config::detail
