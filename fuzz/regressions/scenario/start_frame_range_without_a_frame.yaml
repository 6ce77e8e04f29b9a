# scenarios/eval/random_across.yaml with fewer clips and later starts (the harness's recordings
# hold 601 frames), plus the sections no shipped scenario has: sensing, calibration, reroutes.
name: random_across_short
seed: 3
physics_timestep: 0.002
control_period: 0.02
data:
  subject: S9
  action: eating
  subaction: 1
  start_frame: 0
  duration: 10.0
person:
  position: [1.00, 0.00, 0.00]
  yaw_deg: 180
  apply_root_motion: false
robot:
  base_position: [0.0, 0.0, 0.75]
  waypoints:
    - [0.45, 0.20, 0.85]
    - [0.40, 0.00, 1.05]
  joint_speed_fraction: 0.5
  profile: trapezoidal
  dwell_time: 0.2
controller:
  mode: constant_velocity
  human_speed_rule: fixed
  scaling_law: exact
  reaction_time: 0.1
  iso_floor: true
  reroute: false
  reroute_max_candidates: 2
  check_horizon: 0.3
recording:
  video: false
  camera: side
  width: 320
  height: 240
  fps: 10
  overlay: false
  regions: true
predictor:
  forecaster: gp
  model: ""
  occupancy: sampled
  samples: 50
  sampling: independent
  update_period: 0.04
  kappa: 3
  root_motion: false
  root_model: constant_velocity
  root_acceleration_sd: 1.0
  calibration: [1.5]
sensing:
  latency: 0.08
  dropout: 0.1
vary:
  clips:
    - {subject: S9, action: eating, subaction: 1}
    - {subject: S11, action: phoning, subaction: 2}
  start_frame: [0.5, 0.7]
  position_x: [0.85, 1.3]
  position_y: [-0.4, 0.4]
  yaw_deg: [150, 210]
