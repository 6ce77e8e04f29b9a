# A randomised family: a person and clip of the test subjects across the table, drawn with the start frame, placement,
# replay speed, mirroring and the sensing (latency, dropped frames, position noise) from the seed.
name: random_across
seed: 1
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
vary:                         # a new person, clip, start and placement for every seed
  clips:
    - {subject: S9, action: eating, subaction: 1}
    - {subject: S9, action: greeting, subaction: 1}
    - {subject: S9, action: directions, subaction: 2}
    - {subject: S9, action: phoning, subaction: 1}
    - {subject: S11, action: phoning, subaction: 2}
    - {subject: S11, action: smoking, subaction: 1}
    - {subject: S11, action: discussion, subaction: 1}
    - {subject: S11, action: directions, subaction: 1}
  start_frame: [0, 600]
  position_x: [0.85, 1.3]
  position_y: [-0.4, 0.4]
  yaw_deg: [150, 210]
  speed: [0.8, 1.2]            # the replay's pace (resampled)
  mirror: 0.5                  # half the people mirrored left to right
  latency: [0, 0.08]           # [s] 0 to 2 frames old (3 or more: every forecast is stale, 3.3)
  dropout: [0, 0.2]            # probability a 25 Hz observation is lost
  position_noise: [0, 0.03]    # [m] per-axis sd of the observed joints (Z_d follows)
