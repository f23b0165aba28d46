// Command-line options whose values are an enum's names: the choices CLI11
// checks and the names the outputs write come from one table
// (core/names.hpp).
#pragma once

#include <CLI/CLI.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "qfusion/core/names.hpp"

namespace qfusion::sim::app {

// E's canonical names, in enumerator order.
template <class E>
std::vector<std::string> names_of() {
  std::vector<std::string> v;
  for (const core::EnumName<E>& n : core::EnumNames<E>::names) v.emplace_back(n.name);
  return v;
}

// The option check: one of E's names.
template <class E>
CLI::IsMember is_name_of() {
  return CLI::IsMember(names_of<E>());
}

// The enumerator of a value that is_name_of<E>() admitted.
template <class E>
E enum_of(const std::string& name) {
  if (const auto v = core::from_name<E>(name)) return *v;
  throw std::invalid_argument("unknown name '" + name + "'");
}

}  // namespace qfusion::sim::app
