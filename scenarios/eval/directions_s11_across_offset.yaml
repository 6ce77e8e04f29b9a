# S11 gives directions from the table's -y corner, later in the clip.
name: directions_s11_across_offset
seed: 1
data:
  subject: S11
  action: directions
  subaction: 1
  start_frame: 500
  duration: 10.0
person:
  position: [0.95, -0.35, 0.00]
  yaw_deg: 160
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
