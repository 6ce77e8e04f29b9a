// The forecast of one recorded window as JSON (README "Scripting against the predictor"): what
// `foresight predict --json [--global]` prints and what `foresight eval` saves for the skeleton
// figure.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "foresight/predictor/forecast.h"
#include "foresight/predictor/motion_io.h"

namespace foresight::cli {

struct WindowForecastRequest {
  SequenceId id;
  int frame = -1;          ///< last observed 25 Hz frame T; -1 = the first possible (H - 1)
  int samples = 0;         ///< sampled position trajectories to include
  int stat_samples = 500;  ///< samples behind each mean and covariance (at least `samples`)
  SamplingMode sampling = SamplingMode::kCoherent;
  std::uint64_t seed = 0;
  /// Also the forecast with the root motion applied ("global"): positions in the heading frame
  /// of the last observed root pose, and the root's own forecast (learned if the model has a
  /// root forecaster, else constant velocity). Needs the 50 Hz recording.
  bool global = false;
};

/// Forecasts the window of `motion_25hz` (the recording id, downsampled to 25 Hz) ending at
/// request.frame and returns the documented JSON object; model_path is only recorded in it.
/// With request.global, motion_50hz (the same recording at the file's 50 Hz, whose root
/// increments place the body) adds the "global" object.
/// @throws InputError if the frame leaves too few observed or future frames, naming the range
/// @throws std::invalid_argument if request.global and motion_50hz is null
nlohmann::json MakeWindowForecastJson(const MotionPredictor& predictor, const Motion& motion_25hz,
                                      const WindowForecastRequest& request,
                                      const std::string& model_path,
                                      const Motion* motion_50hz = nullptr);

}  // namespace foresight::cli
