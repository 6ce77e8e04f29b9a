// The simulation's two special doubles, defined once: each .cc defining its own in an anonymous
// namespace would clash in a unity build (FORESIGHT_UNITY_BUILD, CMakeLists.txt).
#pragma once

#include <limits>

namespace foresight::sim {

inline constexpr double kInfinity = std::numeric_limits<double>::infinity();
inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

}  // namespace foresight::sim
