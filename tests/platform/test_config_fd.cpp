// qfusiond configuration for fast classical input: can.fd (given, or derived
// from engine.classical.rate_hz) and [output] decimation, with their errors.
#include <catch2/catch.hpp>

#include <string>

#include "config_test_helpers.hpp"
#include "qfusion/config/daemon_config.hpp"

using namespace qfusion;
using namespace qfusion::config::config_test;
using config::DaemonConfig;

TEST_CASE("can.fd follows the classical rate unless given") {
  DaemonConfig c;
  REQUIRE(parse("", c).ok);
  CHECK_FALSE(c.can.fd);
  CHECK(c.output.decimation == 1);
  REQUIRE(parse("[engine.classical]\nrate_hz = 1000.0\n", c).ok);
  CHECK_FALSE(c.can.fd);  // 1 kHz still fits classic CAN
  REQUIRE(parse("[engine.classical]\nrate_hz = 4000.0\n", c).ok);
  CHECK(c.can.fd);
  REQUIRE(parse("[engine.classical]\nrate_hz = 4000.0\n[can]\nfd = false\n", c).ok);
  CHECK_FALSE(c.can.fd);
  REQUIRE(parse("[can]\nfd = true\n", c).ok);
  CHECK(c.can.fd);
}

TEST_CASE("output.decimation is read and checked") {
  DaemonConfig c;
  REQUIRE(parse("[output]\ndecimation = 20\n", c).ok);
  CHECK(c.output.decimation == 20);
  REQUIRE(parse("[output]\ndecimation = 1000\n", c).ok);
  CHECK(c.output.decimation == 1000);
  expect_error("[output]\ndecimation = 0\n", "output.decimation", "1 (a fused frame per classical sample) .. 1000");
  expect_error("[output]\ndecimation = 1001\n", "output.decimation");
  expect_error("[output]\ndecimation = 2.5\n", "output.decimation");
  expect_error("[output]\nrate_hz = 200\n", "unknown key 'output.rate_hz'");
  expect_error("[can]\nfd = \"yes\"\n", "can.fd");
}

TEST_CASE("can.ids.classical_batch is read, checked against the other ids, extended with the rest") {
  DaemonConfig c;
  REQUIRE(parse("", c).ok);
  CHECK(c.can.ids.classical_batch == 0x101u);
  REQUIRE(parse("[can.ids]\nclassical_batch = 0x123\n", c).ok);
  CHECK(c.can.ids.classical_batch == 0x123u);
  REQUIRE(parse("[can.ids]\nextended = true\nclassical_batch = 0x1234567\n", c).ok);
  CHECK(c.can.ids.classical_batch == (0x1234567u | protocol::kCanEffFlag));
  expect_error("[can.ids]\nclassical_batch = 0x800\n", "can.ids.classical_batch", "0 .. 0x7FF");
  expect_error("[can.ids]\nclassical_batch = 0x100\n", "can.ids: the ids must all be different", "classical_batch");
  expect_error("[can.ids]\nclassical_batch = 0x210\n", "can.ids: the ids must all be different");
}

TEST_CASE("the example config shows the fast-input keys at their defaults") {
  DaemonConfig c;
  const config::ConfigResult r = config::load_config_file(QFUSION_EXAMPLE_CONFIG, c);
  INFO(r.message());
  REQUIRE(r.ok);
  CHECK_FALSE(c.can.fd);
  CHECK(c.output.decimation == 1);
  CHECK(c.can.ids.classical_batch == 0x101u);
}
