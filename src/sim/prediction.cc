// The GP predictor in the simulation (prediction.h).
#include "foresight/sim/prediction.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>

#include "foresight/predictor/calibration.h"
#include "foresight/predictor/error.h"
#include "foresight/predictor/random.h"
#include "foresight/sim/share_dir.h"
#include "numeric.h"

namespace foresight::sim {
namespace {

using Clock = std::chrono::steady_clock;
// Root poses used for the root's velocity (RootMotionOptions::velocity_window): 0.2 s at 25 Hz.
constexpr int kRootVelocityWindow = 5;
constexpr double kHorizons[] = {0.4, 1.0, 2.0};

}  // namespace

const std::vector<int>& PartJoints() {
  static const std::vector<int> joints = [] {
    std::vector<int> out;
    for (const HumanPartSpec& spec : HumanPartTable()) {
      for (int j : {spec.joint_from, spec.joint_to}) {
        if (std::find(out.begin(), out.end(), j) == out.end()) out.push_back(j);
      }
    }
    return out;
  }();
  return joints;
}

std::filesystem::path DefaultModelPath() { return FindShareDir("models") / "p1_6d.fsgp"; }

std::filesystem::path ResolveModelPath(const std::string& model,
                                       const std::filesystem::path& scenario_file) {
  std::vector<std::filesystem::path> candidates;
  if (model.empty()) {
    candidates.push_back(DefaultModelPath());
  } else {
    const std::filesystem::path p(model);
    candidates.push_back(p);
    if (p.is_relative()) {
      candidates.push_back(FindShareDir("models").parent_path() / p);
    }
  }
  std::string looked;
  for (const auto& c : candidates) {
    std::error_code ec;
    if (std::filesystem::is_regular_file(c, ec)) return c;
    looked += (looked.empty() ? "" : ", ") + c.string();
  }
  throw InputError(scenario_file, 0,
                   "predictor.model '" + (model.empty() ? DefaultModelPath().string() : model) +
                       "' not found (looked at " + looked + ")");
}

PredictorModel LoadScenarioModel(const PredictorOptions& options,
                                 const std::filesystem::path& scenario_file,
                                 std::filesystem::path* resolved) {
  const std::filesystem::path path = ResolveModelPath(options.model, scenario_file);
  if (resolved != nullptr) *resolved = path;
  PredictorModel model;
  try {
    model = LoadPredictorModel(path);
  } catch (const std::exception& e) {
    throw InputError(scenario_file, 0, std::string("predictor.model: ") + e.what());
  }
  if (options.root_model == "learned" && !model.root.has_value()) {
    throw InputError(scenario_file, 0,
                     "predictor.root_model is 'learned' but " + path.string() +
                         " has no root forecaster (train one with foresight train, or use "
                         "root_model: auto)");
  }
  return model;
}

Eigen::MatrixXd BuildInputWindow(const Motion& motion, int start_frame, int keyframe,
                                 int num_input_frames) {
  FORESIGHT_THROW_UNLESS(num_input_frames >= 1);
  FORESIGHT_THROW_UNLESS(keyframe >= 0 && start_frame >= 0);
  const long newest = start_frame + 2L * keyframe;
  FORESIGHT_THROW_UNLESS(newest < motion.num_frames(), "keyframe past the recording's end");
  // The recording's first frame of the same parity: the 25 Hz series of the replay starts there.
  const long first = start_frame % 2;
  Eigen::MatrixXd window(motion.values.rows(), num_input_frames);
  for (int i = 0; i < num_input_frames; ++i) {
    const long f = newest - 2L * (num_input_frames - 1 - i);
    window.col(i) = motion.values.col(std::max(f, first));
  }
  return window;
}

bool PredictedRegionOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error != nullptr) *error = "PredictedRegionOptions::" + message;
    return false;
  };
  if (!(kappa > 0.0) || !std::isfinite(kappa)) return fail("kappa must be finite and > 0");
  if (!(human_uncertainty >= 0.0) || !std::isfinite(human_uncertainty)) {
    return fail("human_uncertainty must be finite and >= 0");
  }
  for (size_t k = 0; k < calibration.size(); ++k) {
    if (!(calibration[k] >= 1.0) || !std::isfinite(calibration[k])) {
      return fail("calibration[" + std::to_string(k) + "] = " + std::to_string(calibration[k]) +
                  "; must be finite and >= 1");
    }
  }
  return body.IsValid(error);
}

double PredictedRegionOptions::CalibrationAt(int k) const {
  if (calibration.empty()) return 1.0;
  if (calibration.size() == 1) return calibration[0];
  return k >= 1 && k <= static_cast<int>(calibration.size()) ? calibration[k - 1] : 1.0;
}

std::vector<std::vector<Capsule>> CalcPredictedRegions(const Occupancy& occupancy_W,
                                                       const PredictedRegionOptions& options) {
  std::string error;
  FORESIGHT_THROW_UNLESS(options.IsValid(&error), error);
  const int F = occupancy_W.num_steps();
  FORESIGHT_THROW_UNLESS(F >= 1, "the occupancy has no predicted step");
  FORESIGHT_THROW_UNLESS(static_cast<int>(occupancy_W.sigma_p_HJ.size()) == F + 1,
                         "mean and sigma step counts differ");
  for (int k = 0; k <= F; ++k) {
    FORESIGHT_THROW_UNLESS(occupancy_W.mean_p_HJ[k].cols() == kNumJoints &&
                               occupancy_W.sigma_p_HJ[k].cols() == kNumJoints,
                           "occupancy positions must be 3 x 32");
  }
  const auto table = HumanPartTable();
  std::vector<std::vector<Capsule>> regions(F, std::vector<Capsule>(table.size()));
  for (int k = 1; k <= F; ++k) {
    const Eigen::Matrix3Xd& mu = occupancy_W.mean_p_HJ[k];
    const Eigen::Matrix3Xd& sigma = occupancy_W.sigma_p_HJ[k];
    // The motion from k to k + 1 (for the last step, from F - 1 to F).
    const Eigen::Matrix3Xd& from = occupancy_W.mean_p_HJ[k < F ? k : F - 1];
    const Eigen::Matrix3Xd& to = occupancy_W.mean_p_HJ[k < F ? k + 1 : F];
    for (size_t i = 0; i < table.size(); ++i) {
      const HumanPartSpec& spec = table[i];
      const double r_part = HumanPartRadius(spec.part, options.body);
      const int a = spec.joint_from, b = spec.joint_to;
      const double kappa = options.kappa * options.CalibrationAt(k);
      const double rho_a = kappa * sigma.col(a).maxCoeff() + r_part + options.human_uncertainty;
      const double rho_b = kappa * sigma.col(b).maxCoeff() + r_part + options.human_uncertainty;
      const double displacement =
          std::max((to.col(a) - from.col(a)).norm(), (to.col(b) - from.col(b)).norm());
      // The hull of the two joints' balls (separation.h): a point between them is within the
      // interpolation of their radii.
      regions[k - 1][i] = Capsule::Tapered(mu.col(a), mu.col(b), rho_a + 0.5 * displacement,
                                           rho_b + 0.5 * displacement);
    }
  }
  return regions;
}

double CalcPredictedSeparation(std::span<const Capsule> robot,
                               const std::vector<std::vector<Capsule>>& regions) {
  double d_min = kInfinity;
  for (const auto& step : regions) {
    for (const Capsule& r : robot) {
      for (const Capsule& h : step) {
        if (CalcCapsuleDistanceLowerBound(r, h) < d_min) {
          d_min = std::min(d_min, CalcCapsuleDistance(r, h).distance);
        }
      }
    }
  }
  return d_min;
}

std::vector<Capsule> RemoveContainedCapsules(std::span<const Capsule> capsules) {
  // a is inside b when both of a's end balls are (b is convex); touching from inside counts.
  constexpr double kTouch = 1e-12;  // [m]
  auto inside = [](const Capsule& a, const Capsule& b) {
    return CalcPointCapsuleDistance(a.p0, b) + a.radius0() <= kTouch &&
           CalcPointCapsuleDistance(a.p1, b) + a.radius1() <= kTouch;
  };
  std::vector<Capsule> out;
  for (size_t i = 0; i < capsules.size(); ++i) {
    bool redundant = false;
    for (size_t j = 0; j < capsules.size() && !redundant; ++j) {
      if (j == i || !inside(capsules[i], capsules[j])) continue;
      // Mutually contained (equal) capsules: keep the first of them.
      redundant = !(inside(capsules[j], capsules[i]) && i < j);
    }
    if (!redundant) out.push_back(capsules[i]);
  }
  return out;
}

std::uint64_t PredictionSeed(std::uint64_t scenario_seed, int update_index) {
  // splitmix64 of the seed, then of the index mixed in.
  return SplitMix64(SplitMix64(scenario_seed) ^ static_cast<std::uint64_t>(update_index));
}

HumanPredictor::HumanPredictor(MotionPredictor predictor, const PredictorOptions& options,
                               const PredictedRegionOptions& regions)
    : predictor_(std::move(predictor)), options_(options), regions_(regions) {
  std::string error;
  FORESIGHT_THROW_UNLESS(regions.IsValid(&error), error);
  FORESIGHT_THROW_UNLESS(options.samples >= 1, "PredictorOptions::samples must be >= 1");
  FORESIGHT_THROW_UNLESS(options.root_acceleration_sd >= 0.0,
                         "PredictorOptions::root_acceleration_sd must be >= 0");
  const auto& root = predictor_.model().root;
  FORESIGHT_THROW_UNLESS(options.root_model != "learned" || root.has_value(),
                         "predictor.root_model is 'learned' but the model has no root forecaster");
  if (root.has_value() && options.root_model != "constant_velocity") root_.emplace(*root);
}

PredictionUpdate HumanPredictor::Update(const Motion& motion, int start_frame,
                                        const HumanReplay& replay, int keyframe, std::uint64_t seed,
                                        const ObservationNoise* noise) const {
  FORESIGHT_THROW_UNLESS(keyframe >= 0 && keyframe < replay.num_keyframes());
  PredictionUpdate out;
  out.keyframe = keyframe;
  out.t_observed = keyframe * HumanReplay::kKeyframeDt;
  // The input and the replay's poses are prepared outside the timed part: a tracker delivers
  // them; the latency is the predictor's own work.
  const Eigen::MatrixXd past =
      BuildInputWindow(motion, start_frame, keyframe, predictor_.num_input_frames());
  std::vector<Eigen::Isometry3d> past_X_WH;
  RootMotionOptions root;
  root.velocity_window = kRootVelocityWindow;
  root.acceleration_sd = options_.root_motion ? options_.root_acceleration_sd : 0.0;
  root.pose_dt = HumanReplay::kKeyframeDt;
  root.up = Eigen::Vector3d::UnitZ();
  const int num_poses = root_ ? root_->num_past_poses() : kRootVelocityWindow + 1;
  HumanPose pose;
  const int oldest = options_.root_motion ? std::max(0, keyframe - num_poses + 1) : keyframe;
  for (int k = oldest; k <= keyframe; ++k) {
    replay.CalcKeyframePose(k, &pose);
    if (noise != nullptr) pose.X_WH.translation() += noise->RootOffset(k);
    past_X_WH.push_back(pose.X_WH);
  }

  const auto start = Clock::now();
  const Forecast forecast = predictor_.CalcForecast(past);
  SamplingOptions sampling;
  sampling.num_samples = options_.samples;
  sampling.mode = options_.sampling;
  sampling.seed = seed;
  const Occupancy occupancy_H =
      options_.occupancy == "sampled"
          ? predictor_.CalcOccupancy(forecast, past.rightCols(1), sampling)
          : predictor_.CalcOccupancyLinearized(forecast, past.rightCols(1));
  if (root_ && options_.root_motion) {
    const Forecast root_forecast = root_->CalcForecast(past_X_WH, root.up);
    out.occupancy_W = ApplyRootForecast(occupancy_H, root_forecast, past_X_WH.back(), root.up);
  } else {
    out.occupancy_W = ApplyRootMotion(occupancy_H, past_X_WH, root);
  }
  // A frozen root's regions cover the body's own motion only: their own factors.
  ScaleOccupancySpread(
      predictor_.model().calibration.PositionScale(CalcBodyActivity(past), !options_.root_motion),
      &out.occupancy_W);
  out.latency_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  out.regions = CalcPredictedRegions(out.occupancy_W, regions_);
  return out;
}

std::span<const double> PredictionMetricHorizons() { return kHorizons; }

PredictionMetrics::PredictionMetrics(const PredictorOptions& options, std::string model_path,
                                     double duration)
    : duration_(duration) {
  summary_.forecaster = options.forecaster;
  summary_.model = std::move(model_path);
  summary_.occupancy = options.occupancy;
  summary_.samples = options.samples;
  summary_.sampling = options.sampling;
  summary_.update_period = options.update_period;
  summary_.kappa = options.kappa;
  summary_.root_motion = options.root_motion;
  summary_.root_model = options.root_motion ? "constant_velocity" : "frozen";
  for (double h : kHorizons) {
    HorizonMetrics m;
    m.horizon = h;
    m.step = static_cast<int>(std::lround(h / HumanReplay::kKeyframeDt));
    summary_.horizons.push_back(m);
  }
}

void PredictionMetrics::Add(const PredictionUpdate& update, const HumanReplay& replay, double t) {
  const size_t n = summary_.horizons.size();
  UpdateRecord record{t,
                      update.t_observed,
                      update.latency_ms,
                      std::vector<double>(n, kNaN),
                      std::vector<double>(n, kNaN),
                      std::vector<double>(n, kNaN),
                      std::vector<double>(n, kNaN)};
  const auto& joints = PartJoints();
  for (size_t h = 0; h < n; ++h) {
    const HorizonMetrics& m = summary_.horizons[h];
    if (update.t_observed + m.horizon > duration_ + 1e-9) continue;
    if (m.step > update.occupancy_W.num_steps()) continue;
    const int truth_keyframe = update.keyframe + m.step;
    if (truth_keyframe >= replay.num_keyframes()) continue;
    replay.CalcKeyframePose(truth_keyframe, &truth_);
    const Eigen::Matrix3Xd& mean = update.occupancy_W.mean_p_HJ[m.step];
    const Eigen::Matrix3Xd& sigma = update.occupancy_W.sigma_p_HJ[m.step];
    // Joints without spread have nothing to cover and are not counted, unless no joint has
    // any (an exact forecast, the oracle's: then every joint is judged, inside if exact).
    const bool exact = (sigma(Eigen::all, joints).array() <= kFixedSpread).all();
    double covered = 0.0, counted = 0.0, error_sum = 0.0;
    for (int j : joints) {
      const double error = (truth_.p_WJ.col(j) - mean.col(j)).norm();
      error_sum += error;
      const double spread = sigma.col(j).maxCoeff();
      if (!exact && !(spread > kFixedSpread)) continue;
      counted += 1.0;
      covered += error <= summary_.kappa * spread ? 1.0 : 0.0;
    }
    double radius = 0.0;
    for (const Capsule& c : update.regions[m.step - 1]) radius += c.radius;
    radius /= static_cast<double>(update.regions[m.step - 1].size());
    record.covered[h] = covered;
    record.counted[h] = counted;
    record.error_sum[h] = error_sum;
    record.radius[h] = radius;
  }
  records_.push_back(std::move(record));
}

std::string PredictionMetrics::FormatCsv() const {
  std::string out = "t,t_observed,latency_ms";
  for (const HorizonMetrics& m : summary_.horizons) {
    char h[16];
    std::snprintf(h, sizeof(h), "%.1f", m.horizon);
    for (const char* name : {"coverage_", "mpjpe_", "radius_"}) out += std::string(",") + name + h;
  }
  out += "\n";
  const double num_joints = static_cast<double>(PartJoints().size());
  char field[32];
  const auto add = [&](double v, const char* format) {
    if (std::isfinite(v)) {
      std::snprintf(field, sizeof(field), format, v);
      out += field;
    }
  };
  for (const UpdateRecord& r : records_) {
    add(r.t, "%.3f");
    out += ',';
    add(r.t_observed, "%.3f");
    out += ',';
    add(r.latency_ms, "%.3f");
    for (size_t h = 0; h < r.radius.size(); ++h) {
      out += ',';
      add(r.counted[h] > 0.0 ? r.covered[h] / r.counted[h] : kNaN, "%.6g");
      out += ',';
      add(r.error_sum[h] / num_joints, "%.6g");
      out += ',';
      add(r.radius[h], "%.6g");
    }
    out += '\n';
  }
  return out;
}

PredictionSummary PredictionMetrics::Summary() const {
  PredictionSummary s = summary_;
  s.num_updates = static_cast<int>(records_.size());
  if (!records_.empty()) {
    std::vector<double> sorted;
    for (const UpdateRecord& r : records_) sorted.push_back(r.latency_ms);
    std::sort(sorted.begin(), sorted.end());
    const size_t n = sorted.size();
    s.latency_ms_mean = std::accumulate(sorted.begin(), sorted.end(), 0.0) / n;
    s.latency_ms_median = n % 2 == 1 ? sorted[n / 2] : 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]);
    s.latency_ms_max = sorted.back();
  }
  const double num_joints = static_cast<double>(PartJoints().size());
  for (size_t h = 0; h < s.horizons.size(); ++h) {
    HorizonMetrics& m = s.horizons[h];
    double covered = 0.0, counted = 0.0, error_sum = 0.0, radius_sum = 0.0;
    for (const UpdateRecord& r : records_) {
      if (std::isnan(r.radius[h])) continue;
      covered += r.covered[h];
      counted += r.counted[h];
      error_sum += r.error_sum[h];
      radius_sum += r.radius[h];
      ++m.num_updates;
    }
    if (m.num_updates == 0) continue;
    m.coverage = counted > 0.0 ? covered / counted : kNaN;
    m.mpjpe = error_sum / (num_joints * m.num_updates);
    m.region_radius_mean = radius_sum / m.num_updates;
  }
  return s;
}

nlohmann::json PredictionSummary::ToJson() const {
  nlohmann::json j;
  j["forecaster"] = ForecasterKindToString(forecaster);
  if (forecaster == ForecasterKind::kNone) {
    j["note"] = "no prediction (predictor.forecaster: none)";
    return j;
  }
  j["model"] = model;
  j["occupancy"] = occupancy;
  j["samples"] = samples;
  j["sampling"] = SamplingModeToString(sampling);
  j["update_period"] = update_period;
  j["kappa"] = kappa;
  j["root_motion"] = root_motion;
  j["root_model"] = root_model;
  j["num_updates"] = num_updates;
  j["latency_ms"] = {
      {"mean", latency_ms_mean}, {"median", latency_ms_median}, {"max", latency_ms_max}};
  nlohmann::json horizons = nlohmann::json::object();
  for (const HorizonMetrics& m : this->horizons) {
    char key[16];
    std::snprintf(key, sizeof(key), "%.1f", m.horizon);
    nlohmann::json h;
    h["step"] = m.step;
    h["num_updates"] = m.num_updates;
    // No update reached this horizon inside the run: no numbers rather than zeros.
    auto value = [&](double v) { return m.num_updates > 0 ? nlohmann::json(v) : nlohmann::json(); };
    h["coverage"] = value(m.coverage);
    h["mpjpe"] = value(m.mpjpe);
    h["region_radius_mean"] = value(m.region_radius_mean);
    horizons[key] = h;
  }
  j["horizons"] = horizons;
  j["coverage_note"] =
      "coverage: fraction of the true joint positions (17 joints of the body parts) inside the "
      "joint sphere of radius kappa * max sigma; body radii and Z_d are not included, nor the "
      "joints without spread (a frozen root's hips and upper legs)";
  return j;
}

}  // namespace foresight::sim
