// privilege_probe --keep LIST [--user NAME]: runs the daemon's privilege drop
// (linux_backend::drop_privileges) with the given set, prints its summary and
// "ready", then waits (up to 20 s) to be inspected through /proc/PID/status
// and killed. The linux backend's kept set cannot be seen through qfusiond
// here (no CAN interface on the test host), so privilege_test.sh checks it
// on this probe, and the sim backend's empty set on qfusiond itself.
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <string>

#include "qfusion/linux/privileges.hpp"

namespace lb = qfusion::linux_backend;

int main(int argc, char** argv) {
  lb::PrivilegeRequest req;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    std::string err;
    if (k == "--keep") {
      if (v != "none" && !lb::parse_capability_names(v, req.keep, err)) {
        std::fprintf(stderr, "privilege_probe: %s\n", err.c_str());
        return 2;
      }
    } else if (k == "--user") {
      req.user = v;
    } else {
      std::fprintf(stderr, "usage: privilege_probe --keep LIST [--user NAME]\n");
      return 2;
    }
  }
  lb::PrivilegeReport rep;
  std::string err;
  if (!lb::drop_privileges(req, rep, err)) {
    std::printf("failed: %s\n", err.c_str());
    return 1;
  }
  std::printf("%s\nready\n", rep.summary().c_str());
  std::fflush(stdout);
  for (int i = 0; i < 200; ++i) ::usleep(100000);
  return 0;
}
