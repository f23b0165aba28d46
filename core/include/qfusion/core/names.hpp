// The names of the configurable enums: one spelling each, written by the
// JSON / CSV outputs and the text reports and read by the daemon's
// configuration and the simulator's options.
//
// A table lists the canonical names in enumerator order; an alias is an
// older spelling that configuration files may still hold (read, never
// written). Lookups are constexpr and neither allocate nor throw; callers
// that report an unknown name list the table's names themselves
// (EnumNames<E>::names).
#pragma once

#include <optional>
#include <span>
#include <string_view>

#include "qfusion/core/config.hpp"

namespace qfusion::core {

template <class E>
struct EnumName {
  E value;
  const char* name;  // NUL-terminated: usable by printf and as a string_view
};

// Specialised for each named enum: `names` (canonical) and `aliases`.
template <class E>
struct EnumNames;

inline constexpr EnumName<Mode> kModeNames[] = {{Mode::Paper, "paper"}, {Mode::QFusion, "qfusion"}};

inline constexpr EnumName<QuantumNoise> kQuantumNoiseNames[] = {
    {QuantumNoise::Acceleration, "accel"},
    {QuantumNoise::Projection, "projection"},
    {QuantumNoise::Detection, "detection"},
};
// The daemon's configuration used to spell it out.
inline constexpr EnumName<QuantumNoise> kQuantumNoiseAliases[] = {{QuantumNoise::Acceleration, "acceleration"}};

inline constexpr EnumName<SigmaChoice> kSigmaChoiceNames[] = {{SigmaChoice::Formula, "formula"},
                                                              {SigmaChoice::Paper, "paper"}};

inline constexpr EnumName<DualCombine> kDualCombineNames[] = {{DualCombine::Switch, "switch"},
                                                              {DualCombine::Weighted, "weighted"}};

template <>
struct EnumNames<Mode> {
  static constexpr std::span<const EnumName<Mode>> names{kModeNames};
  static constexpr std::span<const EnumName<Mode>> aliases{};
};
template <>
struct EnumNames<QuantumNoise> {
  static constexpr std::span<const EnumName<QuantumNoise>> names{kQuantumNoiseNames};
  static constexpr std::span<const EnumName<QuantumNoise>> aliases{kQuantumNoiseAliases};
};
template <>
struct EnumNames<SigmaChoice> {
  static constexpr std::span<const EnumName<SigmaChoice>> names{kSigmaChoiceNames};
  static constexpr std::span<const EnumName<SigmaChoice>> aliases{};
};
template <>
struct EnumNames<DualCombine> {
  static constexpr std::span<const EnumName<DualCombine>> names{kDualCombineNames};
  static constexpr std::span<const EnumName<DualCombine>> aliases{};
};

// The canonical name; "invalid" for a value outside the enum.
template <class E>
constexpr const char* name_of(E e) {
  for (const EnumName<E>& n : EnumNames<E>::names) {
    if (n.value == e) return n.name;
  }
  return "invalid";
}

// The enumerator of a canonical name (command lines, outputs).
template <class E>
constexpr std::optional<E> from_name(std::string_view s) {
  for (const EnumName<E>& n : EnumNames<E>::names) {
    if (s == n.name) return n.value;
  }
  return std::nullopt;
}

// A canonical name or an alias (configuration files).
template <class E>
constexpr std::optional<E> from_name_or_alias(std::string_view s) {
  if (const std::optional<E> v = from_name<E>(s)) return v;
  for (const EnumName<E>& n : EnumNames<E>::aliases) {
    if (s == n.name) return n.value;
  }
  return std::nullopt;
}

constexpr const char* to_string(Mode m) { return name_of(m); }
constexpr const char* to_string(QuantumNoise n) { return name_of(n); }
constexpr const char* to_string(SigmaChoice s) { return name_of(s); }
constexpr const char* to_string(DualCombine d) { return name_of(d); }

}  // namespace qfusion::core
