# S9 walks in from the front-left, 20 deg off the robot's axis.
name: walking_s9_side
seed: 1
data:
  subject: S9
  action: walking
  subaction: 2
  start_frame: 0
  duration: 10.0
person:
  position: [2.00, 0.60, 0.00]
  yaw_deg: 200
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
recording:
  video: true
  camera: overview
  width: 640
  height: 480
predictor:
  root_motion: true
