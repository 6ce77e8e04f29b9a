# A scenario with a misspelt controller key (tests/cli/cli_tests.cmake: cli_validate_unknown_key).
data:
  subject: S9
  action: directions
  duration: 1.0
person:
  position: [1.0, 0.0, 0.0]
robot:
  waypoints: [[0.45, 0.25, 0.85], [0.40, 0.00, 1.05]]
controller:
  reaction_tme: 0.1
