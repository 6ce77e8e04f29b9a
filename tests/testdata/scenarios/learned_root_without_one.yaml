# A valid scenario that asks for the learned root of a model without one
# (cli_validate_learned_root_without_one, cli_run_learned_root_without_one).
data:
  subject: S9
  action: directions
  duration: 1.0
person:
  position: [1.0, 0.0, 0.0]
robot:
  waypoints: [[0.45, 0.25, 0.85], [0.40, 0.00, 1.05]]
predictor:
  model: models/p1_6d_paper.fsgp
  root_model: learned
