// qfusiond configuration, enum names: every canonical name (core/names.hpp)
// is read, the old spelling is still read, an unknown name lists the valid ones.
#include <catch2/catch.hpp>

#include <string>
#include <vector>

#include "config_test_helpers.hpp"
#include "qfusion/config/daemon_config.hpp"

using namespace qfusion;
using namespace qfusion::config::config_test;
using config::DaemonConfig;

TEST_CASE("enum keys read every canonical name (core/names.hpp)") {
  for (const auto& n : core::EnumNames<core::Mode>::names) {
    DaemonConfig c;
    REQUIRE(parse(std::string("[engine]\nmode = \"") + n.name + "\"\n", c).ok);
    CHECK(c.engine.mode == n.value);
  }
  for (const auto& n : core::EnumNames<core::DualCombine>::names) {
    DaemonConfig c;
    REQUIRE(parse(std::string("[engine]\ndual = \"") + n.name + "\"\n", c).ok);
    CHECK(c.engine.dual == n.value);
  }
  for (const auto& n : core::EnumNames<core::QuantumNoise>::names) {
    DaemonConfig c;
    // detection needs a sigma; the others ignore it.
    REQUIRE(parse(std::string("[engine.quantum]\nmodel = \"") + n.name + "\"\ndetection_sigma = 0.01\n", c).ok);
    CHECK(c.engine.quantum.model == n.value);
  }
  for (const auto& n : core::EnumNames<core::SigmaChoice>::names) {
    DaemonConfig c;
    REQUIRE(parse(std::string("[engine.quantum]\nsigma_choice = \"") + n.name + "\"\n", c).ok);
    CHECK(c.engine.quantum.sigma_choice == n.value);
  }
  for (const auto& n : config::kBackendNames) {
    DaemonConfig c;
    REQUIRE(parse(std::string("backend = \"") + n.name + "\"\n", c).ok);
    CHECK(c.backend == n.value);
    CHECK(std::string(config::to_string(n.value)) == n.name);
  }
}

TEST_CASE("the old spelling quantum.model = \"acceleration\" is still read") {
  DaemonConfig c;
  c.engine.quantum.model = core::QuantumNoise::Detection;
  const config::ConfigResult r = parse("[engine.quantum]\nmodel = \"acceleration\"\n", c);
  INFO(r.message());
  REQUIRE(r.ok);
  CHECK(c.engine.quantum.model == core::QuantumNoise::Acceleration);
  DaemonConfig d;
  REQUIRE(parse("[engine.quantum]\nmodel = \"accel\"\n", d).ok);
  CHECK(d.engine.quantum.model == core::QuantumNoise::Acceleration);
}

TEST_CASE("an unknown enum name is refused with the valid names listed") {
  CHECK(errors_of("[engine.quantum]\nmodel = \"magic\"\n") ==
        std::vector<std::string>{"engine.quantum.model = \"magic\": must be \"accel\", \"projection\" or \"detection\" "
                                 "(also read: \"acceleration\" for \"accel\") (line 2)"});
  // The keys without an alias give the messages they always gave.
  CHECK(errors_of("[engine]\nmode = \"fast\"\n") ==
        std::vector<std::string>{"engine.mode = \"fast\": must be \"paper\" or \"qfusion\" (line 2)"});
  CHECK(errors_of("[engine]\ndual = \"both\"\n") ==
        std::vector<std::string>{"engine.dual = \"both\": must be \"switch\" or \"weighted\" (line 2)"});
  CHECK(errors_of("[engine.quantum]\nsigma_choice = 3\n") ==
        std::vector<std::string>{"engine.quantum.sigma_choice: must be a string: \"formula\" or \"paper\", got an "
                                 "integer (line 2)"});
  CHECK(errors_of("backend = \"can\"\n") ==
        std::vector<std::string>{"backend = \"can\": must be \"linux\", \"sim\" or \"auto\" (linux when "
                                 "can.interface is set, else sim) (line 1)"});
}
