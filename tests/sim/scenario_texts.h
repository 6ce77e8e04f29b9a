// Scenario texts shared by the sim tests (line and column numbers in the scenario tests' expected
// messages refer to them).
#pragma once

namespace foresight::sim::test_scenarios {

/// A valid minimal scenario: 11 lines, so a section appended starts at line 12.
inline constexpr const char* kMinimal = R"(data:
  subject: S9
  action: walking
  duration: 3.0
person:
  position: [1.0, 0.0, 0.0]
robot:
  waypoints:
    - [0.45, 0.25, 0.85]
    - [0.45, -0.25, 0.85]
)";

/// A 0.6 s run of S9 gesturing 1.2 m from the robot: controller none, a tiny video, the GP with
/// few samples.
inline constexpr const char* kShortRun = R"(
name: short
physics_timestep: 0.002
control_period: 0.01
data:
  subject: S9
  action: directions
  subaction: 1
  start_frame: 0
  duration: 0.6
person:
  position: [1.2, 0.0, 0.0]
  yaw_deg: 180
robot:
  waypoints:
    - [0.45, 0.25, 0.85]
    - [0.40, 0.00, 1.05]
  dwell_time: 0.1
controller:
  mode: none
recording:
  video: true
  width: 96
  height: 72
  fps: 10
predictor:
  samples: 16
)";

}  // namespace foresight::sim::test_scenarios
