# S11 smokes at the table's +y side.
name: smoking_s11_left
seed: 1
data:
  subject: S11
  action: smoking
  subaction: 1
  start_frame: 0
  duration: 10.0
person:
  position: [0.30, 0.85, 0.00]
  yaw_deg: -90
  apply_root_motion: false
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
  root_motion: false
