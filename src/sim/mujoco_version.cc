// The MuJoCo library version this build runs against (for summaries and `foresight info`).
#include "foresight/sim/mujoco_version.h"

#include <mujoco/mujoco.h>

namespace foresight::sim {

std::string MujocoVersion() { return mj_versionString(); }

}  // namespace foresight::sim
