# S11 phones at the table beside the robot (standing at its +y side, facing the table) while the
# robot works on the near half of the table top.
name: shared_table
seed: 1
physics_timestep: 0.002
control_period: 0.01
data:
  subject: S11
  action: phoning
  subaction: 1
  start_frame: 0
  duration: 10.0
person:
  position: [0.3, 0.85, 0.0]  # on the floor, 0.4 m beside the table's +y edge (y = 0.45)
  yaw_deg: -90                # facing the table (-y)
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
  fps: 25
  overlay: true
predictor:                    # the default GP model; the replayed root is frozen here
  root_motion: false          # (person.apply_root_motion: false), so the forecast's root is too
