# S9 walks into the cell: the recording's root motion carries the person from 2.2 m away toward
# the table while the robot keeps picking and placing; the reactive controller slows and stops it.
name: walking_approach
seed: 1
physics_timestep: 0.002
control_period: 0.01
data:
  subject: S9
  action: walking
  subaction: 1
  start_frame: 0
  duration: 12.0
person:
  position: [2.2, 0.0, 0.0]   # on the floor, 2.2 m in front of the robot
  yaw_deg: 180                # walking toward the robot (-x)
  apply_root_motion: true
robot:
  base_position: [0.0, 0.0, 0.75]
  waypoints:
    - [0.50, 0.30, 0.85]
    - [0.45, 0.00, 1.05]
    - [0.50, -0.30, 0.85]
    - [0.45, 0.00, 1.05]
  joint_speed_fraction: 1.0
  profile: quintic
  dwell_time: 0.1
controller:
  mode: gp
  human_speed_rule: iso13855
  scaling_law: linear
recording:
  video: true
  camera: overview
  width: 640
  height: 480
  fps: 25
  overlay: true
  regions: true               # the predicted regions at 0.4 / 1.0 / 2.0 s (green, amber, red)
predictor:
  forecaster: gp              # the trained GP predictor (none: no prediction)
  model: ""                   # empty: the committed default, models/p1_6d.fsgp
  occupancy: linearized       # body forecast to positions to first order (sampled: 200 draws)
  update_period: 0.04         # [s] 25 Hz, like the data
  kappa: 2.80                 # region radius = kappa * sigma + body radius + Z_d (safety.md 3.2)
  root_motion: true           # the forecast walks with the person
  root_model: auto            # the model's learned root forecaster (constant_velocity: the baseline)
