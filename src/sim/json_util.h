// JSON helpers of the run outputs: a number that may be infinite or absent becomes null.
#pragma once

#include <cmath>
#include <nlohmann/json.hpp>
#include <optional>

namespace foresight::sim::internal {

inline nlohmann::json FiniteOrNull(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
}

template <typename T>
nlohmann::json OptionalOrNull(const std::optional<T>& v) {
  return v.has_value() ? nlohmann::json(*v) : nlohmann::json();
}

}  // namespace foresight::sim::internal
