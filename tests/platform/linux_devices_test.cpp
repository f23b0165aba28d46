// Device set-up failures are reported with a message naming the key, and
// never crash (on this kernel PF_CAN may not even exist; on a kernel with CAN
// the interface does not). The kernel stacks themselves are tested in tests/hil.
#include <catch2/catch.hpp>
#include <string>

#include "qfusion/linux/can_socket.hpp"
#include "qfusion/linux/gpio_trigger.hpp"
#include "qfusion/linux/rt_setup.hpp"

using namespace qfusion::linux_backend;

TEST_CASE("can socket: a missing interface or CAN stack is an error with a message") {
  CanSocket s;
  CanSocketConfig c;
  c.interface = "qfnone0";
  c.rx_ids = {0x100, 0x110};
  std::string err;
  CHECK_FALSE(s.open(c, err));
  CHECK_FALSE(err.empty());
  CHECK(s.fd() < 0);
  c.interface = "an-interface-name-far-too-long";
  err.clear();
  CHECK_FALSE(s.open(c, err));
  CHECK_FALSE(err.empty());
}

TEST_CASE("gpio trigger: a missing chip is an error naming gpio.chip") {
  GpioTrigger g;
  GpioConfig c;
  c.chip = "qfusion-no-such-chip";
  c.line = "AI_TRIGGER";
  std::string err;
  CHECK_FALSE(g.open(c, err));
  CHECK(err.find("gpio.chip") != std::string::npos);
  CHECK(g.fd() < 0);
}

TEST_CASE("rt set-up: steps that are not permitted are warnings, never fatal") {
  RtConfig c;
  c.lock_memory = false;  // keep the test process as it is
  c.fifo_priority = 0;
  c.cpu = 0;
  c.stack_prefault = 64 * 1024;
  const RtReport r = apply_rt(c);
  CHECK(r.prefaulted >= 64 * 1024);
  CHECK((r.pinned || !r.warnings.empty()));
}
