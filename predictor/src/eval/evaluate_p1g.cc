// EvaluateP1g and its pieces (evaluation.h, section "P1g"): P1's windows in the frame L of the
// last observed root pose, with the root motion kept.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include "eval/eval_internal.h"
#include "foresight/predictor/calibration.h"
#include "foresight/predictor/error.h"
#include "foresight/predictor/evaluation.h"
#include "foresight/predictor/kinematics.h"
#include "foresight/predictor/skeleton.h"

namespace foresight {

namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

const Vector3d kUp = Vector3d::UnitY();  // the archive's vertical, and L's

void CheckFiftyHertz(const Motion& motion) {
  FORESIGHT_THROW_UNLESS(std::abs(motion.fps - kArchiveFps) < 1e-9,
                         motion.id.ToString() + " is at " + std::to_string(motion.fps) +
                             " Hz; p1g needs the archive's 50 Hz (LoadOptions::downsample_to_25hz "
                             "= false)");
}

// The occupancy moved rigidly by X (mean X p, covariance R cov Rᵀ).
Occupancy TransformOccupancy(const Occupancy& in, const Eigen::Isometry3d& X) {
  Occupancy out = in;
  const Matrix3d& R = X.linear();
  for (std::size_t k = 0; k < in.mean_p_HJ.size(); ++k) {
    out.mean_p_HJ[k] = (R * in.mean_p_HJ[k]).colwise() + X.translation();
    for (std::size_t j = 0; j < in.cov_p_HJ[k].size(); ++j) {
      Matrix3d cov = R * in.cov_p_HJ[k][j] * R.transpose();
      cov = (0.5 * (cov + cov.transpose())).eval();
      out.cov_p_HJ[k][j] = cov;
      out.sigma_p_HJ[k].col(j) = cov.diagonal().cwiseMax(0.0).cwiseSqrt();
    }
  }
  return out;
}

// CRPS of N(mu, sigma²) at y (Gneiting and Raftery 2007); the absolute error for sigma = 0.
double GaussianCrps(double mu, double sigma, double y) {
  if (!(sigma > 1e-15)) return std::abs(y - mu);
  const double z = (y - mu) / sigma;
  const double pdf = std::exp(-0.5 * z * z) / std::sqrt(2.0 * std::numbers::pi);
  const double cdf = 0.5 * std::erfc(-z / std::numbers::sqrt2);
  return sigma * (z * (2.0 * cdf - 1.0) + 2.0 * pdf - 1.0 / std::sqrt(std::numbers::pi));
}

constexpr double kAxis95 = 1.959963984540054;  // the central 95 % interval of a Gaussian

GlobalWindowMetrics ZeroMetrics(int F) {
  GlobalWindowMetrics m;
  for (Eigen::VectorXd* v : {&m.root_error, &m.root_covered, &m.root_radius, &m.mpjpe, &m.crps,
                             &m.coverage, &m.coverage_axis, &m.radius}) {
    v->setZero(F);
  }
  return m;
}

// Applies f(a, b) to every curve pair of a and b.
template <typename Fn>
void ForEachCurve(GlobalWindowMetrics* a, const GlobalWindowMetrics& b, Fn&& f) {
  f(&a->root_error, b.root_error);
  f(&a->root_covered, b.root_covered);
  f(&a->root_radius, b.root_radius);
  f(&a->mpjpe, b.mpjpe);
  f(&a->crps, b.crps);
  f(&a->coverage, b.coverage);
  f(&a->coverage_axis, b.coverage_axis);
  f(&a->radius, b.radius);
}

// Sums of window metrics in the order they are added, then the means.
struct CurveSum {
  int count = 0;
  GlobalWindowMetrics sum;
  void Add(const GlobalWindowMetrics& m) {
    if (count == 0) sum = ZeroMetrics(static_cast<int>(m.mpjpe.size()));
    ForEachCurve(&sum, m, [](Eigen::VectorXd* s, const Eigen::VectorXd& x) { *s += x; });
    ++count;
  }
  GlobalMetricCurves Finalize() const {
    GlobalMetricCurves out;
    out.num_windows = count;
    out.mean = sum;
    ForEachCurve(&out.mean, sum, [&](Eigen::VectorXd* s, const Eigen::VectorXd&) { *s /= count; });
    const Eigen::Index F = out.mean.root_error.size();
    out.root_ade.resize(F);
    double running = 0.0;
    for (Eigen::Index k = 0; k < F; ++k) {
      running += out.mean.root_error[k];
      out.root_ade[k] = running / static_cast<double>(k + 1);
    }
    return out;
  }
};

}  // namespace

MotionSet DownsampleMotionSet(const MotionSet& motions_50hz) {
  MotionSet out;
  out.file_num_frames = motions_50hz.file_num_frames;
  out.missing = motions_50hz.missing;
  out.excluded = motions_50hz.excluded;
  out.motions.reserve(motions_50hz.motions.size());
  for (const Motion& m : motions_50hz.motions) {
    CheckFiftyHertz(m);
    out.motions.push_back(DownsampleTo25Hz(m));
  }
  return out;
}

GlobalWindow MakeGlobalWindow(const Motion& motion, const RootTrajectory& root, int start, int H,
                              int F) {
  CheckFiftyHertz(motion);
  FORESIGHT_THROW_UNLESS(H >= 1 && F >= 1, "H and F must be >= 1");
  const int last_frame = 2 * (start + H + F - 1);  // 50 Hz
  FORESIGHT_THROW_UNLESS(start >= 0 && last_frame < motion.num_frames(),
                         "the window at 25 Hz frame " + std::to_string(start) + " (H " +
                             std::to_string(H) + ", F " + std::to_string(F) + ") does not fit " +
                             motion.id.ToString() + "'s " + std::to_string(motion.num_frames()) +
                             " frames at 50 Hz");
  FORESIGHT_THROW_UNLESS(root.size() >= motion.num_frames(),
                         "the root trajectory has " + std::to_string(root.size()) +
                             " frames, the recording " + std::to_string(motion.num_frames()));
  const Skeleton& skeleton = H36mSkeleton();
  const int last_observed = 2 * (start + H - 1);
  const Eigen::Isometry3d X_LA = root.Pose(last_observed).inverse();
  GlobalWindow w;
  w.past_values.resize(kArchiveValuesPerFrame, H);
  w.past_X_LH.resize(H);
  for (int i = 0; i < H; ++i) {
    const int f = 2 * (start + i);
    w.past_values.col(i) = motion.values.col(f);
    w.past_X_LH[i] = X_LA * root.Pose(f);
  }
  w.past_X_LH.back() = Eigen::Isometry3d::Identity();  // exactly, not X⁻¹ X
  std::vector<Eigen::Isometry3d> future(F + 1);
  future[0] = Eigen::Isometry3d::Identity();
  w.true_p_LJ.resize(F);
  for (int k = 1; k <= F; ++k) {
    const int f = last_observed + 2 * k;
    future[k] = X_LA * root.Pose(f);
    const Eigen::Matrix3Xd p_HJ =
        CalcJointPositionsFromArchiveFrame(skeleton, motion.values.col(f));
    w.true_p_LJ[k - 1] = (future[k].linear() * p_HJ).colwise() + future[k].translation();
  }
  w.true_root_path = CalcRelativeRootPath(future, 0, kUp).rightCols(F);
  return w;
}

std::string GlobalRootMethodToString(GlobalRootMethod method) {
  switch (method) {
    case GlobalRootMethod::kStill:
      return "still";
    case GlobalRootMethod::kConstantVelocity:
      return "constant_velocity";
    case GlobalRootMethod::kLearned:
      return "learned";
  }
  FORESIGHT_DEMAND(false);
  return "";
}

GlobalMethodList MakeP1gMethods(const PredictorModel& model, std::vector<std::string>* notes) {
  GlobalMethodList methods;
  GlobalMethod zero;
  zero.name = "zero_velocity";
  zero.description = "zero velocity: the last observed pose, root still, no spread";
  zero.gp_body = false;
  zero.root = GlobalRootMethod::kStill;
  methods.push_back(zero);

  GlobalMethod cv;
  cv.name = "constant_velocity";
  cv.constant_velocity.up = kUp;
  {
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "GP body occupancy with the constant-velocity root (ApplyRootMotion: velocity "
                  "over the last %d intervals, acceleration sd %.2f m/s^2)",
                  cv.constant_velocity.velocity_window, cv.constant_velocity.acceleration_sd);
    cv.description = buf;
  }
  cv.gp_body = true;
  cv.root = GlobalRootMethod::kConstantVelocity;
  methods.push_back(cv);

  if (model.root.has_value()) {
    GlobalMethod learned;
    learned.name = "learned_root";
    learned.description =
        "GP body occupancy with the learned root forecast (RootForecaster, ApplyRootForecast)";
    learned.gp_body = true;
    learned.root = GlobalRootMethod::kLearned;
    learned.learned_root = std::make_shared<const RootForecaster>(*model.root);
    if (learned.learned_root->num_steps() != model.window.num_output_frames) {
      throw InputError("the model's root forecaster has " +
                       std::to_string(learned.learned_root->num_steps()) + " steps, its body " +
                       std::to_string(model.window.num_output_frames));
    }
    if (notes != nullptr && model.root->num_past_poses > model.window.num_input_frames) {
      notes->push_back("learned_root: the root model takes " +
                       std::to_string(model.root->num_past_poses) + " past poses, the window " +
                       std::to_string(model.window.num_input_frames) +
                       "; the oldest observed pose is repeated (RootForecaster::CalcForecast)");
    }
    methods.push_back(learned);
  } else if (notes != nullptr) {
    notes->push_back(
        "learned_root left out: the model has no root forecaster (foresight train trains one "
        "beside the body)");
  }
  const ModelCalibration& cal = model.calibration;
  auto scales = [](const std::vector<double>& v) {
    return std::any_of(v.begin(), v.end(), [](double c) { return c != 1.0; });
  };
  const bool widens =
      scales(cal.position_scale) ||
      std::any_of(cal.activity_position_scale.begin(), cal.activity_position_scale.end(), scales);
  if (!cal.position_scale.empty() && !widens && notes != nullptr) {
    notes->push_back(methods.back().name +
                     " is the model as the simulation uses it: its position calibration factors "
                     "are all 1");
  }
  if (widens) {
    GlobalMethod calibrated = methods.back();
    calibrated.name += "_calibrated";
    calibrated.description +=
        cal.activity_position_scale.empty()
            ? ", with the model's per-step position calibration"
            : ", with the model's per-step position calibration for the window's body activity";
    calibrated.position_calibration = cal;
    methods.push_back(calibrated);
    if (notes != nullptr) {
      notes->push_back(calibrated.name + ": " + methods[methods.size() - 2].name +
                       " with the model's position_scale applied after the root (fitted on: " +
                       (model.calibration.fitted_on.empty() ? std::string("not recorded")
                                                            : model.calibration.fitted_on) +
                       ")");
    }
  }
  return methods;
}

Occupancy MakeStillOccupancy(const Eigen::Ref<const Eigen::VectorXd>& last_values, int F) {
  FORESIGHT_THROW_UNLESS(F >= 1, "F must be >= 1");
  const Eigen::Matrix3Xd p_HJ = CalcJointPositionsFromArchiveFrame(H36mSkeleton(), last_values);
  Occupancy occ;
  occ.dt = 1.0 / kProtocolFps;
  occ.mean_p_HJ.assign(F + 1, p_HJ);
  occ.sigma_p_HJ.assign(F + 1, Eigen::Matrix3Xd::Zero(3, p_HJ.cols()));
  occ.cov_p_HJ.assign(F + 1, std::vector<Matrix3d>(p_HJ.cols(), Matrix3d::Zero()));
  return occ;
}

Occupancy CalcGlobalOccupancy(const GlobalMethod& method, const Occupancy& body_H,
                              const GlobalWindow& window) {
  const int F = static_cast<int>(window.true_p_LJ.size());
  FORESIGHT_THROW_UNLESS(!window.past_X_LH.empty() && window.past_values.cols() >= 1,
                         "the window has no observed frames");
  const Occupancy still =
      method.gp_body ? Occupancy{} : MakeStillOccupancy(window.past_values.rightCols(1), F);
  const Occupancy& body = method.gp_body ? body_H : still;
  FORESIGHT_THROW_UNLESS(body.num_steps() == F, "the body occupancy has " +
                                                    std::to_string(body.num_steps()) +
                                                    " steps, the window " + std::to_string(F));
  Occupancy out;
  switch (method.root) {
    case GlobalRootMethod::kStill:
      out = TransformOccupancy(body, window.past_X_LH.back());
      break;
    case GlobalRootMethod::kConstantVelocity:
      FORESIGHT_THROW_UNLESS(method.constant_velocity.up.isApprox(kUp, 1e-12),
                             "frame L is vertical along +y; constant_velocity.up must be +y");
      out = ApplyRootMotion(body, window.past_X_LH, method.constant_velocity);
      break;
    case GlobalRootMethod::kLearned: {
      FORESIGHT_THROW_UNLESS(method.learned_root != nullptr,
                             method.name + ": a learned root method needs a RootForecaster");
      const Forecast root = method.learned_root->CalcForecast(window.past_X_LH, kUp);
      out = ApplyRootForecast(body, root, window.past_X_LH.back(), kUp);
      break;
    }
  }
  if (method.position_calibration.has_value()) {
    const std::span<const double> scale =
        method.position_calibration->PositionScale(CalcBodyActivity(window.past_values));
    FORESIGHT_THROW_UNLESS(static_cast<int>(scale.size()) == F,
                           method.name + ": the position calibration has " +
                               std::to_string(scale.size()) + " steps, not " + std::to_string(F));
    ScaleOccupancySpread(scale, &out);
  }
  return out;
}

GlobalWindowMetrics CalcGlobalWindowMetrics(const Occupancy& occ,
                                            std::span<const Eigen::Matrix3Xd> true_p_LJ,
                                            double kappa) {
  const int F = static_cast<int>(true_p_LJ.size());
  FORESIGHT_THROW_UNLESS(
      F >= 1 && occ.num_steps() == F && occ.sigma_p_HJ.size() == occ.mean_p_HJ.size(),
      "the occupancy has " + std::to_string(occ.num_steps()) + " steps, the truth " +
          std::to_string(F));
  FORESIGHT_THROW_UNLESS(kappa > 0, "kappa must be > 0");
  const auto kept = KeptJoints();
  const int J = static_cast<int>(kept.size());
  GlobalWindowMetrics m = ZeroMetrics(F);
  for (int k = 1; k <= F; ++k) {
    const Eigen::Matrix3Xd& mean = occ.mean_p_HJ[k];
    const Eigen::Matrix3Xd& sigma = occ.sigma_p_HJ[k];
    const Eigen::Matrix3Xd& truth = true_p_LJ[k - 1];
    FORESIGHT_THROW_UNLESS(
        mean.cols() == kNumJoints && sigma.cols() == kNumJoints && truth.cols() == kNumJoints,
        "step " + std::to_string(k) + " does not have 32 joints");
    const int i = k - 1;
    // The root: joint 0, the FK's origin of H; horizontal error (L's up is +y).
    const Vector3d d0 = truth.col(0) - mean.col(0);
    m.root_error[i] = std::hypot(d0.x(), d0.z());
    m.root_radius[i] = kappa * sigma.col(0).maxCoeff();
    m.root_covered[i] = d0.norm() <= m.root_radius[i] ? 1.0 : 0.0;
    double error = 0.0, crps = 0.0, covered = 0.0, covered_axis = 0.0, radius = 0.0;
    for (const int j : kept) {
      const Vector3d d = truth.col(j) - mean.col(j);
      const double r = kappa * sigma.col(j).maxCoeff();
      error += d.norm();
      radius += r;
      covered += d.norm() <= r ? 1.0 : 0.0;
      for (int c = 0; c < 3; ++c) {
        crps += GaussianCrps(mean(c, j), sigma(c, j), truth(c, j));
        covered_axis += std::abs(d[c]) <= kAxis95 * sigma(c, j) ? 1.0 : 0.0;
      }
    }
    m.mpjpe[i] = error / J;
    m.radius[i] = radius / J;
    m.coverage[i] = covered / J;
    m.crps[i] = crps / (3.0 * J);
    m.coverage_axis[i] = covered_axis / (3.0 * J);
  }
  return m;
}

P1gResult EvaluateP1g(const GlobalMethodList& methods,
                      std::shared_ptr<const MotionPredictor> predictor, const MotionSet& test_50hz,
                      const TestWindowSelection& selection, const EvaluationOptions& options) {
  std::string problem;
  FORESIGHT_THROW_UNLESS(options.IsValid(&problem), problem);
  FORESIGHT_THROW_UNLESS(!methods.empty(), "no methods");
  FORESIGHT_THROW_UNLESS(selection.num_windows() > 0, "the selection has no windows");
  const internal::Clock::time_point start = internal::Clock::now();
  const int H = selection.window.num_input_frames, F = selection.window.num_output_frames;
  const bool any_gp =
      std::any_of(methods.begin(), methods.end(), [](const GlobalMethod& m) { return m.gp_body; });
  if (any_gp) {
    FORESIGHT_THROW_UNLESS(predictor != nullptr, "a GP-body method needs the predictor");
    FORESIGHT_THROW_UNLESS(
        predictor->num_input_frames() == H && predictor->num_output_frames() == F,
        "the model forecasts H " + std::to_string(predictor->num_input_frames()) + " -> F " +
            std::to_string(predictor->num_output_frames()) + ", the selection has H " +
            std::to_string(H) + " -> F " + std::to_string(F));
  }
  const int W = options.max_windows > 0 ? std::min(options.max_windows, selection.num_windows())
                                        : selection.num_windows();
  const int M = static_cast<int>(methods.size());

  // The integrated root of every recording a window uses, once.
  std::vector<RootTrajectory> roots(test_50hz.num_sequences());
  for (int w = 0; w < W; ++w) {
    const int s = selection.windows[w].sequence;
    FORESIGHT_THROW_UNLESS(s >= 0 && s < test_50hz.num_sequences(), "window sequence out of range");
    if (roots[s].size() == 0) {
      const Motion& motion = test_50hz.motions[s];
      CheckFiftyHertz(motion);
      roots[s] = IntegrateRootTrajectory(motion.values, 0, motion.num_frames() - 1);
    }
  }

  std::vector<std::vector<GlobalWindowMetrics>> per_window(W);
  internal::ParallelOverWindows<int>(
      W, options, [] { return 0; },
      [&](int w, int*) {
        const WindowRef& ref = selection.windows[w];
        const GlobalWindow window =
            MakeGlobalWindow(test_50hz.motions[ref.sequence], roots[ref.sequence], ref.start, H, F);
        Occupancy body_H;
        if (any_gp) {
          const Forecast forecast = predictor->CalcForecast(window.past_values);
          body_H =
              predictor->CalcOccupancy(forecast, window.past_values.col(H - 1),
                                       SamplingOptions{options.num_samples, SamplingMode::kCoherent,
                                                       DeriveWindowSeed(options.seed, w, 0)});
        }
        std::vector<GlobalWindowMetrics>& out = per_window[w];
        out.reserve(M);
        for (const GlobalMethod& method : methods) {
          out.push_back(CalcGlobalWindowMetrics(CalcGlobalOccupancy(method, body_H, window),
                                                window.true_p_LJ));
        }
      },
      [](const int&) {});

  P1gResult result;
  result.selection = internal::MakeSelectionInfo(test_50hz, selection, W);
  for (int m = 0; m < M; ++m) {
    CurveSum all;
    std::map<std::string, CurveSum> group;
    for (int w = 0; w < W; ++w) {
      all.Add(per_window[w][m]);
      group[selection.ids[w].action].Add(per_window[w][m]);
    }
    P1gMethodResult r;
    r.name = methods[m].name;
    r.description = methods[m].description;
    r.deterministic = !methods[m].gp_body;
    r.num_samples = methods[m].gp_body ? options.num_samples : 1;
    r.summary.all = all.Finalize();
    for (const auto& [action, sum] : group) r.summary.group[action] = sum.Finalize();
    result.methods.push_back(std::move(r));
  }
  result.wall_seconds = internal::SecondsSince(start);
  return result;
}

}  // namespace foresight
