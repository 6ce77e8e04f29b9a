# S9 sits down on the floor beside the table (root motion: the hips go down).
name: sittingdown_s9_left
seed: 1
data:
  subject: S9
  action: sittingdown
  subaction: 1
  start_frame: 0
  duration: 10.0
person:
  position: [0.30, 0.90, 0.00]
  yaw_deg: -90
  apply_root_motion: true
robot:
  base_position: [0.0, 0.0, 0.75]
  waypoints:
    - [0.45, 0.20, 0.85]
    - [0.35, 0.00, 1.05]
    - [0.45, -0.30, 0.85]
    - [0.35, 0.00, 1.05]
  joint_speed_fraction: 1.0
  profile: quintic
  dwell_time: 0.1
controller:
  mode: gp
recording:
  video: true
  camera: side
  width: 640
  height: 480
predictor:
  root_motion: true
