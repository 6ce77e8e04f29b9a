// The forecaster of a run (run_forecast.h).
#include "foresight/sim/run_forecast.h"

#include <array>
#include <chrono>
#include <cmath>
#include <string>

#include "enum_names.h"
#include "foresight/predictor/error.h"
#include "foresight/predictor/model_file.h"
#include "foresight/sim/baseline_forecasters.h"
#include "foresight/sim/controller.h"

namespace foresight::sim {
namespace {

using Clock = std::chrono::steady_clock;
constexpr std::array<const char*, 4> kForecastSourceNames = {"none", "gp", "constant_velocity",
                                                             "oracle"};
// The horizon of the baselines: F = 50 steps of 0.04 s (2 s), as the GP's.
constexpr int kBaselineNumSteps = 50;

bool AllFinite(const Eigen::Matrix3Xd& m) { return m.allFinite(); }

}  // namespace

const char* ForecastSourceToString(ForecastSource source) {
  return internal::ToName(source, kForecastSourceNames);
}

ForecastSource SelectForecastSource(const Scenario& scenario) {
  switch (scenario.controller.mode) {
    case ControllerMode::kGp:
      return ForecastSource::kGp;
    case ControllerMode::kConstantVelocity:
      return ForecastSource::kConstantVelocity;
    case ControllerMode::kOracle:
      return ForecastSource::kOracle;
    case ControllerMode::kNone:
    case ControllerMode::kReactive:
      break;
  }
  return scenario.predictor.forecaster == ForecasterKind::kGp ? ForecastSource::kGp
                                                              : ForecastSource::kNone;
}

PredictedRegionOptions MakePredictedRegionOptions(const Scenario& scenario) {
  PredictedRegionOptions regions;
  regions.kappa = scenario.predictor.kappa;
  regions.human_uncertainty = scenario.controller.ssm.human_uncertainty;
  regions.body = scenario.controller.body;
  regions.calibration = scenario.predictor.calibration;
  return regions;
}

bool IsFinitePrediction(const PredictionUpdate& update) {
  for (const auto& m : update.occupancy_W.mean_p_HJ) {
    if (!AllFinite(m)) return false;
  }
  for (const auto& m : update.occupancy_W.sigma_p_HJ) {
    if (!AllFinite(m)) return false;
  }
  for (const auto& step : update.regions) {
    for (const Capsule& c : step) {
      if (!c.p0.allFinite() || !c.p1.allFinite() || !std::isfinite(c.radius)) return false;
    }
  }
  return std::isfinite(update.t_observed);
}

RunForecaster::RunForecaster(const Scenario& scenario, const Motion& motion,
                             const HumanReplay& replay)
    : source_(SelectForecastSource(scenario)),
      motion_(&motion),
      replay_(&replay),
      start_frame_(scenario.data.start_frame),
      predictor_options_(scenario.predictor),
      region_options_(MakePredictedRegionOptions(scenario)),
      noise_(scenario.sensing.position_noise, scenario.seed) {
  FORESIGHT_THROW_UNLESS(source_ != ForecastSource::kNone, "the scenario has no forecaster");
  std::string error;
  FORESIGHT_THROW_UNLESS(region_options_.IsValid(&error), error);
  if (source_ != ForecastSource::kGp) return;
  PredictorModel model = LoadScenarioModel(scenario.predictor, scenario.source, &model_path_);
  try {
    gp_ = std::make_unique<HumanPredictor>(MotionPredictor(std::move(model)), scenario.predictor,
                                           region_options_);
  } catch (const std::exception& e) {
    // A model that loads but cannot be factorised.
    throw InputError(scenario.source, 0, std::string("predictor.model: ") + e.what());
  }
}

RunForecaster::~RunForecaster() = default;

std::string RunForecaster::root_model_name() const {
  if (gp_ == nullptr) return "";
  if (!predictor_options_.root_motion) return "frozen";
  return gp_->uses_learned_root() ? "learned" : "constant_velocity";
}

PredictionUpdate RunForecaster::Update(int keyframe, std::uint64_t seed) const {
  if (source_ == ForecastSource::kGp) {
    return gp_->Update(*motion_, start_frame_, *replay_, keyframe, seed, &noise_);
  }
  FORESIGHT_THROW_UNLESS(keyframe >= 0 && keyframe < replay_->num_keyframes());
  PredictionUpdate out;
  out.keyframe = keyframe;
  out.t_observed = keyframe * HumanReplay::kKeyframeDt;
  if (source_ == ForecastSource::kConstantVelocity) {
    // The two newest observations (a tracker's last two frames; prepared outside the timed part,
    // as the GP's input window); at k = 0 only one exists and the velocity is zero.
    HumanPose previous, last;
    replay_->CalcKeyframePose(std::max(0, keyframe - 1), &previous);
    replay_->CalcKeyframePose(keyframe, &last);
    noise_.Apply(std::max(0, keyframe - 1), &previous);
    noise_.Apply(keyframe, &last);
    const auto start = Clock::now();
    ConstantVelocityOptions options;
    options.num_steps = kBaselineNumSteps;
    options.step_dt = HumanReplay::kKeyframeDt;
    options.observation_dt = HumanReplay::kKeyframeDt;
    options.acceleration_sd = predictor_options_.root_acceleration_sd;
    out.occupancy_W = CalcConstantVelocityOccupancy(previous.p_WJ, last.p_WJ, options);
    out.latency_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  } else {
    const auto start = Clock::now();
    out.occupancy_W = CalcOracleOccupancy(*replay_, keyframe, kBaselineNumSteps);
    out.latency_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  }
  out.regions = CalcPredictedRegions(out.occupancy_W, region_options_);
  return out;
}

}  // namespace foresight::sim
