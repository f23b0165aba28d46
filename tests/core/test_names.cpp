// core/names.hpp: every enumerator has one canonical name and back, the
// names are the outputs' spellings, unknown names are refused, aliases are
// read only where asked for.
#include <catch2/catch.hpp>

#include <cstddef>
#include <string_view>

#include "qfusion/core/names.hpp"

using namespace qfusion;

namespace {

// Every enumerator 0 .. count-1 is in the table, in order, and its name
// maps back to it; the names are distinct.
template <class E>
void check_table(std::size_t count) {
  const auto names = core::EnumNames<E>::names;
  REQUIRE(names.size() == count);
  for (std::size_t i = 0; i < count; ++i) {
    const E e = static_cast<E>(i);
    INFO("enumerator " << i << " named " << core::name_of(e));
    CHECK(names[i].value == e);
    const std::optional<E> back = core::from_name<E>(core::name_of(e));
    REQUIRE(back.has_value());
    CHECK(*back == e);
    CHECK(core::from_name_or_alias<E>(core::name_of(e)) == back);
    for (std::size_t j = i + 1; j < count; ++j) CHECK(std::string_view(names[i].name) != names[j].name);
  }
  // Aliases map to an enumerator but are never written.
  for (const auto& a : core::EnumNames<E>::aliases) {
    CHECK_FALSE(core::from_name<E>(a.name).has_value());
    CHECK(core::from_name_or_alias<E>(a.name) == a.value);
  }
  CHECK_FALSE(core::from_name<E>("").has_value());
  CHECK_FALSE(core::from_name_or_alias<E>("no-such-name").has_value());
  CHECK(std::string_view(core::name_of(static_cast<E>(count))) == "invalid");
}

}  // namespace

TEST_CASE("every configurable enumerator has a name that maps back to it") {
  check_table<core::Mode>(2);
  check_table<core::QuantumNoise>(3);
  check_table<core::SigmaChoice>(2);
  check_table<core::DualCombine>(2);
}

// The JSON, CSV and reports write these; a change here changes outputs.
TEST_CASE("the names are the spellings the outputs write") {
  CHECK(std::string_view(core::to_string(core::Mode::Paper)) == "paper");
  CHECK(std::string_view(core::to_string(core::Mode::QFusion)) == "qfusion");
  CHECK(std::string_view(core::to_string(core::QuantumNoise::Acceleration)) == "accel");
  CHECK(std::string_view(core::to_string(core::QuantumNoise::Projection)) == "projection");
  CHECK(std::string_view(core::to_string(core::QuantumNoise::Detection)) == "detection");
  CHECK(std::string_view(core::to_string(core::SigmaChoice::Formula)) == "formula");
  CHECK(std::string_view(core::to_string(core::SigmaChoice::Paper)) == "paper");
  CHECK(std::string_view(core::to_string(core::DualCombine::Switch)) == "switch");
  CHECK(std::string_view(core::to_string(core::DualCombine::Weighted)) == "weighted");
}

TEST_CASE("names are exact: case, spaces and prefixes are refused") {
  CHECK_FALSE(core::from_name<core::Mode>("Paper").has_value());
  CHECK_FALSE(core::from_name<core::Mode>("paper ").has_value());
  CHECK_FALSE(core::from_name<core::QuantumNoise>("acc").has_value());
  CHECK_FALSE(core::from_name<core::QuantumNoise>("acceleration").has_value());
  CHECK(core::from_name_or_alias<core::QuantumNoise>("acceleration") == core::QuantumNoise::Acceleration);
  CHECK_FALSE(core::from_name_or_alias<core::QuantumNoise>("Acceleration").has_value());
}

// The lookups are usable at compile time (and so allocate nothing).
static_assert(core::from_name<core::DualCombine>("weighted") == core::DualCombine::Weighted);
static_assert(std::string_view(core::name_of(core::SigmaChoice::Paper)) == "paper");
