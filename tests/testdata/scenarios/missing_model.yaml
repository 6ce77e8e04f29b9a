# A valid scenario whose predictor model does not exist (cli_validate_missing_model).
data:
  subject: S9
  action: directions
  duration: 1.0
person:
  position: [1.0, 0.0, 0.0]
robot:
  waypoints: [[0.45, 0.25, 0.85], [0.40, 0.00, 1.05]]
predictor:
  model: models/no_such_model.fsgp
