# Smoke test (a ctest runs it): 3 s of S9 giving directions across the table from the robot,
# the reactive controller, a small video.
name: smoke
seed: 1
physics_timestep: 0.002
control_period: 0.01
data:
  subject: S9
  action: directions
  subaction: 1
  start_frame: 0
  duration: 3.0
person:
  position: [1.0, 0.0, 0.0]   # on the floor, 0.4 m beyond the table's far edge (x = 0.6)
  yaw_deg: 180                # facing the robot (-x)
  apply_root_motion: false
robot:
  base_position: [0.0, 0.0, 0.75]
  waypoints:                  # TCP positions in W: pick, lift, place, lift
    - [0.45, 0.25, 0.85]
    - [0.40, 0.00, 1.05]
    - [0.45, -0.25, 0.85]
    - [0.40, 0.00, 1.05]
  joint_speed_fraction: 1.0
  profile: quintic
  dwell_time: 0.1
controller:
  mode: gp
recording:
  video: true
  camera: overview
  width: 320
  height: 240
  fps: 25
  overlay: true
predictor:                    # the default GP model; the replayed root is frozen here
  root_motion: false          # (person.apply_root_motion: false), so the forecast's root is too
