// Configuration at the boundary: a directory given as the configuration file
// opens as a stream that reads nothing, i.e. would give the defaults.
#include <catch2/catch.hpp>

#include <filesystem>
#include <string>

#include "qfusion/config/daemon_config.hpp"

namespace config = qfusion::config;

TEST_CASE("a directory is refused as the configuration file, by name") {
  const std::string dir = std::filesystem::temp_directory_path().string();
  config::DaemonConfig c;
  const config::ConfigResult r = config::load_config_file(dir, c);
  CHECK_FALSE(r.ok);
  CHECK(r.message().find(dir + ": is a directory") != std::string::npos);
}
