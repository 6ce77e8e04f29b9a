// Name tables for the simulation's enums: one array of names per enum, indexed by value.
#pragma once

#include <array>
#include <cstddef>
#include <string>
#include <string_view>

#include "foresight/predictor/error.h"

namespace foresight::sim::internal {

/// The enum value whose name is `name`; false (value untouched) for an unknown name.
template <typename Enum, size_t N>
bool FromName(std::string_view name, const std::array<const char*, N>& names, Enum* value) {
  for (size_t i = 0; i < N; ++i) {
    if (name == names[i]) {
      *value = static_cast<Enum>(i);
      return true;
    }
  }
  return false;
}

/// The name of an enum value. @throws std::invalid_argument for a value outside the table
template <typename Enum, size_t N>
const char* ToName(Enum value, const std::array<const char*, N>& names) {
  const auto i = static_cast<size_t>(value);
  FORESIGHT_THROW_UNLESS(i < N, "enum value " + std::to_string(i) + " out of range");
  return names[i];
}

}  // namespace foresight::sim::internal
