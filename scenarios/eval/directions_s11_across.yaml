# S11 gives directions across the table, pointing into the workspace.
name: directions_s11_across
seed: 1
data:
  subject: S11
  action: directions
  subaction: 1
  start_frame: 0
  duration: 10.0
person:
  position: [0.95, 0.00, 0.00]
  yaw_deg: 180
  apply_root_motion: false
robot:
  base_position: [0.0, 0.0, 0.75]
  waypoints:
    - [0.45, 0.20, 0.85]
    - [0.40, 0.00, 1.05]
    - [0.45, -0.20, 0.85]
    - [0.40, 0.00, 1.05]
  joint_speed_fraction: 1.0
  profile: quintic
  dwell_time: 0.1
controller:
  mode: gp
recording:
  video: true
  camera: overview
  width: 640
  height: 480
predictor:
  root_motion: false
