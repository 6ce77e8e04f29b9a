// The MuJoCo version in use.
#pragma once

#include <string>

namespace foresight::sim {

/// MuJoCo's own version string, e.g. "2.2.2".
std::string MujocoVersion();

}  // namespace foresight::sim
