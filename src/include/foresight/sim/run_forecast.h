// The forecast a run acts on (safety.md 3, 4.3): one code path for the three forecasters. Every
// update turns an Occupancy in W into the part regions of safety.md 3.2 with the same
// PredictedRegionOptions (kappa, body radii, Z_d), whichever forecaster made it:
//
//   controller.mode     forecaster
//   gp                  the trained GP (HumanPredictor, prediction.h)
//   constant_velocity   CalcConstantVelocityOccupancy of the two newest observed keyframes
//   oracle              CalcOracleOccupancy, the recording's true future (sigma = 0, no
//                       sensing noise: it knows the truth)
//   none, reactive      the GP if predictor.forecaster is gp (regions logged and drawn, not acted
//                       on), else none
//
// The predictive modes name their forecaster, so predictor.forecaster only matters for none and
// reactive (mode gp requires it to be gp: the scenario reader checks that); constant_velocity
// and oracle load no model file.
//
//   RunForecaster forecaster(scenario, motion, replay);
//   PredictionUpdate u = forecaster.Update(keyframe, PredictionSeed(scenario.seed, index));
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>

#include "foresight/predictor/motion_io.h"
#include "foresight/sim/prediction.h"
#include "foresight/sim/replay.h"
#include "foresight/sim/scenario.h"

namespace foresight::sim {

/// Who makes the forecast of a run.
enum class ForecastSource { kNone, kGp, kConstantVelocity, kOracle };
/// "none", "gp", "constant_velocity", "oracle".
const char* ForecastSourceToString(ForecastSource source);
/// The table of the file comment.
ForecastSource SelectForecastSource(const Scenario& scenario);

/// kappa = predictor.kappa, c_k = predictor.calibration, Z_d = controller.human_uncertainty,
/// radii = controller.body.
PredictedRegionOptions MakePredictedRegionOptions(const Scenario& scenario);

/// True if every mean and sigma of the occupancy and every region end point and radius is
/// finite (a non-finite forecast is a forecaster failure, safety.md 3.3).
bool IsFinitePrediction(const PredictionUpdate& update);

/// The forecaster of a run. Holds references to motion and replay (both must outlive it).
class RunForecaster {
 public:
  /// Loads the GP model for ForecastSource::kGp (before the run writes anything).
  /// @throws InputError naming the scenario file if the model is missing or unreadable
  /// @throws std::invalid_argument if SelectForecastSource(scenario) is kNone
  RunForecaster(const Scenario& scenario, const Motion& motion, const HumanReplay& replay);
  ~RunForecaster();

  ForecastSource source() const { return source_; }
  /// The resolved GP model file (empty for the baselines).
  const std::filesystem::path& model_path() const { return model_path_; }
  /// The GP's root model: "learned", "constant_velocity" or "frozen"; empty for the baselines.
  std::string root_model_name() const;

  /// One update from the newest observed replay keyframe k (time k * 0.04 s): occupancy_W,
  /// regions, latency (wall time of the forecaster's own work [ms]). `seed` is used by the GP.
  /// @throws whatever the forecaster throws (the run loop turns it into forecast_failed)
  PredictionUpdate Update(int keyframe, std::uint64_t seed) const;

 private:
  ForecastSource source_;
  const Motion* motion_;
  const HumanReplay* replay_;
  int start_frame_;
  PredictorOptions predictor_options_;
  PredictedRegionOptions region_options_;
  std::filesystem::path model_path_;
  std::unique_ptr<HumanPredictor> gp_;
  ObservationNoise noise_;  ///< sensing.position_noise on what the forecasters observe
};

}  // namespace foresight::sim
