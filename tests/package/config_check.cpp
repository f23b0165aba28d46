// qfusion_config_check FILE [--board]: parses FILE with qfusiond's own
// configuration parser (platform/config) and prints the errors; exit 0 when
// valid, 1 when not, 2 on usage. --board also requires what the packaged
// /etc/qfusion/qfusiond.toml must say for qfusiond.service: the linux
// backend on a real CAN interface, the GPIO trigger on, and state / log
// directories equal to the unit's StateDirectory= / LogsDirectory=.
#include <cstdio>
#include <cstring>
#include <string>

#include "qfusion/config/daemon_config.hpp"

namespace {

int fail(const char* what, const std::string& value) {
  std::fprintf(stderr, "qfusion_config_check: %s (got '%s')\n", what, value.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace qfusion::config;
  if (argc < 2 || argc > 3 || (argc == 3 && std::strcmp(argv[2], "--board") != 0)) {
    std::fprintf(stderr, "usage: qfusion_config_check FILE [--board]\n");
    return 2;
  }
  DaemonConfig c;
  const ConfigResult r = load_config_file(argv[1], c);
  if (!r.ok) {
    std::fprintf(stderr, "qfusion_config_check: %s is invalid:\n%s", argv[1], r.message().c_str());
    return 1;
  }
  if (argc == 3) {
    if (c.backend != Backend::Linux) return fail("backend must be \"linux\"", to_string(c.backend));
    if (c.can.interface.rfind("vcan", 0) == 0) return fail("can.interface must be a real CAN interface", c.can.interface);
    if (!c.gpio.enabled) return fail("gpio.enabled must be true", "false");
    if (c.paths.state_dir != "/var/lib/qfusion") return fail("paths.state_dir must be /var/lib/qfusion", c.paths.state_dir);
    if (c.paths.log_dir != "/var/log/qfusion") return fail("paths.log_dir must be /var/log/qfusion", c.paths.log_dir);
    if (c.recording.dir.rfind("/var/lib/qfusion/", 0) != 0)
      return fail("recording.dir must be under /var/lib/qfusion (ProtectSystem=strict)", c.recording.dir);
  }
  std::printf("%s: valid (backend %s, can %s, gpio %s line %d)\n", argv[1], to_string(c.backend),
              c.can.interface.c_str(), c.gpio.chip.c_str(), c.gpio.line_offset);
  return 0;
}
