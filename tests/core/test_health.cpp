// core::health_of: the health level of a fused output's flags, checked over
// every combination of the eight defined flags (and with undefined bits set).
#include <catch2/catch.hpp>
#include <cstdint>

#include "qfusion/core/counters.hpp"

using namespace qfusion;
using namespace qfusion::hal::fused_flags;

namespace {
constexpr std::uint16_t kFaultFlags = kHeld | kClassicalSaturated | kClassicalGap;
constexpr std::uint16_t kNoAidingFlags = kNoQuantumAiding | kReacquiring;
}  // namespace

TEST_CASE("health: any held, saturated or missing classical reading is a fault, whatever else is set", "[health]") {
  for (unsigned f = 0; f < 256; ++f) {
    const auto flags = static_cast<std::uint16_t>(f);
    INFO("flags 0x" << std::hex << f);
    if (flags & kFaultFlags) CHECK(core::health_of(flags) == core::Health::Fault);
    else CHECK(core::health_of(flags) != core::Health::Fault);
  }
}

TEST_CASE("health: without a fault, no quantum aiding or re-acquiring is classical-only", "[health]") {
  for (unsigned f = 0; f < 256; ++f) {
    const auto flags = static_cast<std::uint16_t>(f);
    if (flags & kFaultFlags) continue;
    INFO("flags 0x" << std::hex << f);
    CHECK((core::health_of(flags) == core::Health::ClassicalOnly) == ((flags & kNoAidingFlags) != 0));
  }
}

TEST_CASE("health: aided and fault-free, ok exactly when the bias converged and no reading is suspect", "[health]") {
  for (unsigned f = 0; f < 256; ++f) {
    const auto flags = static_cast<std::uint16_t>(f);
    if (flags & (kFaultFlags | kNoAidingFlags)) continue;
    INFO("flags 0x" << std::hex << f);
    const bool ok = (flags & kBiasConverged) && !(flags & kClassicalSuspect);
    CHECK(core::health_of(flags) == (ok ? core::Health::Ok : core::Health::Degraded));
  }
}

TEST_CASE("health: worse flags never give a better level, and other bits do not count", "[health]") {
  for (unsigned f = 0; f < 256; ++f) {
    const auto flags = static_cast<std::uint16_t>(f);
    INFO("flags 0x" << std::hex << f);
    // Every flag but kBiasConverged reports a problem: adding one never
    // improves the level (Health is ordered best to worst).
    for (unsigned bit = 1; bit < 8; ++bit) {
      const auto worse = static_cast<std::uint16_t>(flags | (1u << bit));
      CHECK(core::health_of(worse) >= core::health_of(flags));
    }
    // kScaleFactorEstimated and the undefined high bits describe, not judge.
    CHECK(core::health_of(static_cast<std::uint16_t>(flags | kScaleFactorEstimated | 0xFF00u)) ==
          core::health_of(static_cast<std::uint16_t>(flags & ~kScaleFactorEstimated)));
  }
  STATIC_REQUIRE(core::health_of(kBiasConverged) == core::Health::Ok);
}
