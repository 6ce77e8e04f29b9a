# S9 greets across the table: the arms reach into the robot's workspace in front of the person.
name: reach_across
seed: 1
physics_timestep: 0.002
control_period: 0.01
data:
  subject: S9
  action: greeting
  subaction: 1
  start_frame: 0
  duration: 10.0
person:
  position: [0.95, 0.0, 0.0]  # on the floor, 0.35 m beyond the table's far edge (x = 0.6)
  yaw_deg: 180                # facing the robot (-x)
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
  fps: 25
  overlay: true
predictor:                    # the default GP model; the replayed root is frozen here
  root_motion: false          # (person.apply_root_motion: false), so the forecast's root is too
