#include "load_config.hpp"

#include <cstdio>

namespace qfusion::app {

bool load_config_or_report(const char* program, const std::string& path, config::DaemonConfig& cfg) {
  if (path.empty()) return true;
  const config::ConfigResult r = config::load_config_file(path, cfg);
  if (r.ok) return true;
  // message() ends every error with a newline.
  std::fprintf(stderr, "%s: invalid configuration:\n%s", program, r.message().c_str());
  return false;
}

}  // namespace qfusion::app
