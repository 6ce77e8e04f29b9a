// The learned root forecast (root_forecast.h).
#include "foresight/predictor/root_forecast.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <span>
#include <vector>

#include "foresight/predictor/error.h"
#include "foresight/predictor/root_trajectory.h"

namespace foresight {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

/// Weighted least squares for E[y] = A c with c >= 0 (active set: the most negative coefficient
/// is pinned to 0 until none is negative).
Eigen::VectorXd SolveNonNegative(const Eigen::MatrixXd& A, const Eigen::VectorXd& y,
                                 const Eigen::VectorXd& w) {
  const Eigen::Index p = A.cols();
  std::vector<bool> free(static_cast<std::size_t>(p), true);
  const Eigen::MatrixXd Aw = A.array().colwise() * w.array();
  const Eigen::MatrixXd N_all = A.transpose() * Aw;
  const Eigen::VectorXd b_all = Aw.transpose() * y;
  for (Eigen::Index iter = 0; iter < p; ++iter) {
    std::vector<Eigen::Index> cols;
    for (Eigen::Index j = 0; j < p; ++j) {
      if (free[j]) cols.push_back(j);
    }
    Eigen::VectorXd c = Eigen::VectorXd::Zero(p);
    if (cols.empty()) return c;
    const Eigen::Index m = static_cast<Eigen::Index>(cols.size());
    Eigen::MatrixXd N(m, m);
    Eigen::VectorXd b(m);
    for (Eigen::Index i = 0; i < m; ++i) {
      b(i) = b_all(cols[i]);
      for (Eigen::Index j = 0; j < m; ++j) N(i, j) = N_all(cols[i], cols[j]);
    }
    N.diagonal().array() += 1e-12 * (N.diagonal().maxCoeff() + 1e-300);
    const Eigen::VectorXd sol = N.ldlt().solve(b);
    Eigen::Index worst = -1;
    for (Eigen::Index i = 0; i < m; ++i) {
      c(cols[i]) = sol(i);
      if (sol(i) < 0 && (worst < 0 || sol(i) < c(worst))) worst = cols[i];
    }
    if (worst < 0) return c;
    free[worst] = false;
  }
  return Eigen::VectorXd::Zero(p);
}

/// The speed bin of s: the number of edges at or below it.
int SpeedBin(std::span<const double> edges, double s) {
  return static_cast<int>(std::upper_bound(edges.begin(), edges.end(), s) - edges.begin());
}

}  // namespace

const char* RootComponentName(int c) {
  static constexpr const char* kNames[] = {"forward", "lateral", "yaw"};
  FORESIGHT_THROW_UNLESS(c >= 0 && c < kNumRootComponents, "root component out of range");
  return kNames[c];
}

bool RootModel::IsValid(std::string* error) const {
  std::string e;
  const GpConfig& c = params.config();
  const int F = c.output_size;
  auto noise_ok = [&](const Eigen::MatrixXd& m) {
    return m.size() == 0 || (m.rows() == F && m.cols() == kNumRootComponents && m.allFinite() &&
                             m.minCoeff() >= 0.0);
  };
  if (!c.IsValid(&e)) {
  } else if (params.num_groups() != kNumRootComponents) {
    e = "RootModel: " + std::to_string(params.num_groups()) + " GP groups; must be 3";
  } else if (num_past_poses < 2) {
    e = "RootModel::num_past_poses = " + std::to_string(num_past_poses) + "; must be >= 2";
  } else if (c.input_size != kNumRootComponents * (num_past_poses - 1)) {
    e = "RootModel: GP input size " + std::to_string(c.input_size) +
        " != 3 (H - 1) = " + std::to_string(kNumRootComponents * (num_past_poses - 1));
  } else if (!(pose_dt > 0) || !std::isfinite(pose_dt)) {
    e = "RootModel::pose_dt must be finite and > 0";
  } else if (!(input_scale.array() > 0).all() || !(output_scale.array() > 0).all() ||
             !input_scale.allFinite() || !output_scale.allFinite()) {
    e = "RootModel: input_scale and output_scale must be finite and > 0";
  } else if (!noise_ok(noise_a) || !noise_ok(noise_speed) || !noise_ok(noise_yaw_rate) ||
             noise_a.size() != noise_speed.size() || noise_a.size() != noise_yaw_rate.size()) {
    e = "RootModel: the variance model must be empty or three F x 3 matrices of finite values "
        ">= 0";
  } else if (noise_bin_a.size() != noise_bin_edges.size() ||
             (!noise_bin_edges.empty() && noise_a.size() == 0) ||
             !std::is_sorted(noise_bin_edges.begin(), noise_bin_edges.end(),
                             std::less_equal<double>()) ||
             !std::all_of(noise_bin_edges.begin(), noise_bin_edges.end(),
                          [](double e) { return std::isfinite(e) && e > 0.0; }) ||
             !std::all_of(noise_bin_a.begin(), noise_bin_a.end(), [&](const Eigen::MatrixXd& m) {
               return m.size() > 0 && m.rows() == noise_a.rows() && noise_ok(m);
             })) {
    e = "RootModel: the variance model's speed bins must be strictly ascending finite edges > 0 "
        "[m/s], one F x 3 matrix of finite values >= 0 per edge (noise_bin_a), and noise_a";
  } else if (velocity_window < 1 || velocity_window >= num_past_poses) {
    e = "RootModel::velocity_window = " + std::to_string(velocity_window) +
        "; must be in [1, H - 1]";
  }
  if (error != nullptr) *error = e;
  return e.empty();
}

Eigen::MatrixXd RootModel::NoiseIntercept(double speed) const {
  const int bin = SpeedBin(noise_bin_edges, speed);
  return bin == 0 ? noise_a : Eigen::MatrixXd(noise_a + noise_bin_a[bin - 1]);
}

RootInput MakeRootInput(const RootModel& model, const Eigen::Ref<const Eigen::Matrix3Xd>& path) {
  const int H = model.num_past_poses;
  FORESIGHT_THROW_UNLESS(path.cols() >= H, "the root path has fewer than H poses");
  RootInput in;
  in.x.resize(kNumRootComponents * (H - 1));
  for (int c = 0; c < kNumRootComponents; ++c) {
    for (int i = 0; i < H - 1; ++i) in.x(c * (H - 1) + i) = path(c, i) / model.input_scale(c);
  }
  const int n = model.velocity_window;
  const double T = n * model.pose_dt;
  const Eigen::Vector3d back = path.col(H - 1 - n) - path.col(H - 1);
  in.speed = std::hypot(back(0), back(1)) / T;
  in.yaw_rate = std::abs(back(2)) / T;
  return in;
}

RootForecaster::RootForecaster(RootModel model)
    : model_(std::move(model)), gp_([this]() -> const GpParameters& {
        std::string error;
        FORESIGHT_THROW_UNLESS(model_.IsValid(&error), error);
        return model_.params;
      }()) {}

Forecast RootForecaster::CalcGpForecast(const RootInput& input) const {
  const GpConfig& config = gp_.config();
  const int F = config.output_size, L = config.num_latents;
  // The root's predictive noise is its variance model's, never the GP's likelihood.
  FORESIGHT_THROW_UNLESS(config.noise_rank == 0, "a root GP with low-rank noise");
  Forecast f;
  f.num_groups = kNumRootComponents;
  f.num_steps = F;
  f.num_factors = L;
  f.mean.resize(F, kNumRootComponents);
  f.psi.resize(F, static_cast<Eigen::Index>(L) * kNumRootComponents);
  f.noise_var.resize(F, kNumRootComponents);
  GpPrediction p(config);
  for (int g = 0; g < kNumRootComponents; ++g) {
    gp_.Predict(g, input.x, &p);
    const double s = model_.output_scale(g);
    f.mean.col(g) = s * p.mean;
    f.psi.middleCols(static_cast<Eigen::Index>(g) * L, L) = s * p.psi;
    f.noise_var.col(g) = (s * s) * (p.noise_var.array() + p.jitter_y);
  }
  return f;
}

Forecast RootForecaster::CalcForecastFromPath(
    const Eigen::Ref<const Eigen::Matrix3Xd>& path) const {
  const RootInput input = MakeRootInput(model_, path.leftCols(model_.num_past_poses));
  Forecast f = CalcGpForecast(input);
  if (model_.noise_a.size() == 0) return f;
  const double s2 = input.speed * input.speed, w2 = input.yaw_rate * input.yaw_rate;
  f.noise_var =
      (model_.NoiseIntercept(input.speed) + s2 * model_.noise_speed + w2 * model_.noise_yaw_rate)
          .cwiseMax(1e-12);
  return f;
}

Forecast RootForecaster::CalcForecast(std::span<const Eigen::Isometry3d> past_X_OH,
                                      const Eigen::Vector3d& up) const {
  FORESIGHT_THROW_UNLESS(!past_X_OH.empty(), "no past root poses");
  const int H = model_.num_past_poses;
  const int n = static_cast<int>(past_X_OH.size());
  std::vector<Eigen::Isometry3d> poses(H);
  for (int i = 0; i < H; ++i) poses[i] = past_X_OH[std::max(0, n - H + i)];
  return CalcForecastFromPath(CalcRelativeRootPath(poses, H - 1, up));
}

Occupancy ApplyRootForecast(const Occupancy& occupancy_H, const Forecast& root,
                            const Eigen::Isometry3d& X_OH, const Eigen::Vector3d& up) {
  const int num_steps = static_cast<int>(occupancy_H.mean_p_HJ.size());
  FORESIGHT_THROW_UNLESS(root.num_groups == kNumRootComponents, "the root forecast needs 3 groups");
  FORESIGHT_THROW_UNLESS(root.num_steps == num_steps - 1,
                         "the root forecast has " + std::to_string(root.num_steps) +
                             " steps, the occupancy " + std::to_string(num_steps - 1));
  FORESIGHT_THROW_UNLESS(occupancy_H.sigma_p_HJ.size() == occupancy_H.mean_p_HJ.size() &&
                             occupancy_H.cov_p_HJ.size() == occupancy_H.mean_p_HJ.size(),
                         "occupancy mean, sigma and cov must have the same number of steps");
  const HeadingFrame frame = CalcHeadingFrame(X_OH, up);
  const Matrix3d ff = frame.forward * frame.forward.transpose();
  const Matrix3d ll = frame.lateral * frame.lateral.transpose();
  const Eigen::MatrixXd root_var = root.CalcMarginalVariance();
  Occupancy out;
  out.dt = occupancy_H.dt;
  out.mean_p_HJ.resize(num_steps);
  out.sigma_p_HJ.resize(num_steps);
  out.cov_p_HJ.resize(num_steps);
  for (int k = 0; k < num_steps; ++k) {
    const Eigen::Matrix3Xd& mean_HJ = occupancy_H.mean_p_HJ[k];
    const int num_joints = static_cast<int>(mean_HJ.cols());
    FORESIGHT_THROW_UNLESS(occupancy_H.sigma_p_HJ[k].cols() == num_joints &&
                               static_cast<int>(occupancy_H.cov_p_HJ[k].size()) == num_joints,
                           "occupancy step " + std::to_string(k) + " has inconsistent sizes");
    Matrix3d R_k = X_OH.linear();
    Vector3d p_k = frame.origin;
    Matrix3d root_cov = Matrix3d::Zero();
    double yaw_var = 0.0;
    if (k >= 1) {
      R_k = Eigen::AngleAxisd(root.mean(k - 1, 2), up).toRotationMatrix() * R_k;
      p_k += root.mean(k - 1, 0) * frame.forward + root.mean(k - 1, 1) * frame.lateral;
      root_cov = root_var(k - 1, 0) * ff + root_var(k - 1, 1) * ll;
      yaw_var = root_var(k - 1, 2);
    }
    out.mean_p_HJ[k].resize(3, num_joints);
    out.sigma_p_HJ[k].resize(3, num_joints);
    out.cov_p_HJ[k].resize(num_joints);
    for (int j = 0; j < num_joints; ++j) {
      const Vector3d r = R_k * mean_HJ.col(j);
      out.mean_p_HJ[k].col(j) = p_k + r;
      const Vector3d t = up.cross(r);
      Matrix3d cov = R_k * occupancy_H.cov_p_HJ[k][j] * R_k.transpose() + root_cov +
                     yaw_var * t * t.transpose();
      cov = 0.5 * (cov + cov.transpose()).eval();
      out.cov_p_HJ[k][j] = cov;
      out.sigma_p_HJ[k].col(j) = cov.diagonal().cwiseMax(0.0).cwiseSqrt();
    }
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Training

RootWindowSet BuildRootWindows(const MotionSet& motions_50hz, int H, int F, int stride,
                               double start_from_fraction, double end_before_fraction) {
  FORESIGHT_THROW_UNLESS(H >= 2 && F >= 1 && stride >= 1, "bad root window sizes");
  FORESIGHT_THROW_UNLESS(0.0 <= start_from_fraction && start_from_fraction < end_before_fraction &&
                             end_before_fraction <= 1.0,
                         "bad root window fractions");
  RootWindowSet out;
  const Vector3d up = Vector3d::UnitY();  // the archive's vertical
  for (int s_idx = 0; s_idx < motions_50hz.num_sequences(); ++s_idx) {
    const Motion& m = motions_50hz.motions[s_idx];
    if (m.num_frames() < 2) continue;
    const RootTrajectory root = IntegrateRootTrajectory(m.values, 0, m.num_frames() - 1);
    const int T = (m.num_frames() + 1) / 2;  // the 25 Hz frames 0, 2, 4, ... as LoadMotions keeps
    const int first = static_cast<int>(std::floor(start_from_fraction * T));
    const int limit = static_cast<int>(std::floor(end_before_fraction * T));
    std::vector<Eigen::Isometry3d> poses(H + F);
    for (int s = first; s + H + F <= limit; s += stride) {
      for (int i = 0; i < H + F; ++i) poses[i] = root.Pose(2 * (s + i));
      out.paths.push_back(CalcRelativeRootPath(poses, H - 1, up));
      out.sequence.push_back(s_idx);
      out.start.push_back(s);
    }
  }
  return out;
}

std::size_t DropHeadingGlitches(RootWindowSet* windows, double max_yaw_step) {
  FORESIGHT_THROW_UNLESS(max_yaw_step > 0.0, "max_yaw_step must be > 0");
  RootWindowSet kept;
  for (std::size_t i = 0; i < windows->size(); ++i) {
    const Eigen::Matrix3Xd& path = windows->paths[i];
    bool glitch = false;
    for (Eigen::Index c = 1; c < path.cols() && !glitch; ++c) {
      glitch = !(std::abs(path(2, c) - path(2, c - 1)) <= max_yaw_step);  // NaN is one too
    }
    if (glitch) continue;
    kept.paths.push_back(std::move(windows->paths[i]));
    kept.sequence.push_back(windows->sequence[i]);
    kept.start.push_back(windows->start[i]);
  }
  const std::size_t dropped = windows->size() - kept.size();
  *windows = std::move(kept);
  return dropped;
}

GpTrainingData ToRootTrainingData(const RootModel& model, const RootWindowSet& windows) {
  const int H = model.num_past_poses, F = model.params.config().output_size;
  const int D = kNumRootComponents * (H - 1), chunk = D + F;
  GpTrainingData data;
  data.input_size = D;
  data.output_size = F;
  data.series.resize(kNumRootComponents, static_cast<Eigen::Index>(chunk) * windows.size());
  for (std::size_t w = 0; w < windows.size(); ++w) {
    const Eigen::Matrix3Xd& path = windows.paths[w];
    FORESIGHT_THROW_UNLESS(path.cols() == H + F, "root window of the wrong length");
    const RootInput in = MakeRootInput(model, path);
    const Eigen::Index offset = static_cast<Eigen::Index>(w) * chunk;
    for (int g = 0; g < kNumRootComponents; ++g) {
      data.series.row(g).segment(offset, D) = in.x.transpose().cast<float>();
      data.series.row(g).segment(offset + D, F) =
          (path.row(g).segment(H, F) / model.output_scale(g)).cast<float>();
    }
    data.window_starts.push_back(offset);
  }
  return data;
}

RootTrainResult TrainRootModel(const RootTrainOptions& options, const RootWindowSet& train,
                               const RootWindowSet& val, int H, int F,
                               const std::function<void(const EpochReport&)>& progress) {
  if (train.size() == 0) throw InputError("no root training windows (sequences too short?)");
  RootTrainResult result;
  RootModel& model = result.model;
  model.num_past_poses = H;
  // Scales: root mean squares over the training windows (the components are centred at 0 by
  // construction at the reference pose).
  Eigen::Vector3d in_ss = Eigen::Vector3d::Zero(), out_ss = Eigen::Vector3d::Zero();
  for (const auto& path : train.paths) {
    in_ss += path.leftCols(H - 1).rowwise().squaredNorm();
    out_ss += path.rightCols(F).rowwise().squaredNorm();
  }
  const double n = static_cast<double>(train.size());
  model.input_scale = (in_ss / (n * (H - 1))).cwiseSqrt().cwiseMax(1e-6);
  model.output_scale = (out_ss / (n * F)).cwiseSqrt().cwiseMax(1e-6);

  GpConfig config;
  config.input_size = kNumRootComponents * (H - 1);
  config.output_size = F;
  config.num_latents = options.num_latents;
  config.num_inducing = options.num_inducing;
  model.params = GpParameters(config, kNumRootComponents);
  const GpTrainingData train_data = ToRootTrainingData(model, train);
  const GpTrainingData val_data = ToRootTrainingData(model, val);
  TrainOptions to = options.train;
  to.warmup_epochs = std::min(to.warmup_epochs, to.max_epochs - 1);
  InitializeGpParameters(to, train_data, &model.params);
  if (val_data.num_windows() > 0) {
    to.validation_nll = [&](const GpParameters& p) {
      return CalcMeanNll(p, val_data, to.num_threads);
    };
  } else {
    to.validation_nll = {};
  }
  to.progress = progress;
  result.summary = Train(to, train_data, &model.params);
  result.num_training_windows = static_cast<long>(train.size());
  result.num_validation_windows = static_cast<long>(val.size());
  if (result.summary.status == TrainStatus::kFailed) return result;
  if (val.size() > 0) {
    model = FitRootNoiseModel(RootForecaster(model), val, options.noise_speed_edges);
  }
  return result;
}

RootModel FitRootNoiseModel(const RootForecaster& forecaster, const RootWindowSet& windows,
                            std::span<const double> speed_edges, int min_windows_per_bin) {
  RootModel model = forecaster.model();
  const int H = model.num_past_poses, F = forecaster.num_steps();
  const Eigen::Index n = static_cast<Eigen::Index>(windows.size());
  FORESIGHT_THROW_UNLESS(n >= 3, "the variance model needs at least 3 windows");
  FORESIGHT_THROW_UNLESS(std::is_sorted(speed_edges.begin(), speed_edges.end()),
                         "the variance model's speed edges must be ascending");
  // Per window: covariates, and per step and component the residual and the latent variance.
  std::vector<RootInput> inputs;
  std::vector<Eigen::MatrixXd> r2(kNumRootComponents, Eigen::MatrixXd(n, F));
  std::vector<Eigen::MatrixXd> latent(kNumRootComponents, Eigen::MatrixXd(n, F));
  for (Eigen::Index w = 0; w < n; ++w) {
    const Eigen::Matrix3Xd& path = windows.paths[w];
    inputs.push_back(MakeRootInput(model, path));
    const Forecast f = forecaster.CalcGpForecast(inputs.back());
    const Eigen::MatrixXd latent_var = f.CalcMarginalVariance() - f.noise_var;
    for (int g = 0; g < kNumRootComponents; ++g) {
      for (int k = 0; k < F; ++k) {
        const double r = path(g, H + k) - f.mean(k, g);
        r2[g](w, k) = r * r;
        latent[g](w, k) = latent_var(k, g);
      }
    }
  }
  // The speed bins: a bin with too few windows is merged into the one below it (the lowest into
  // the one above), from the top, so that every bin's intercept is measured.
  std::vector<double> edges(speed_edges.begin(), speed_edges.end());
  for (bool merged = true; merged && !edges.empty();) {
    merged = false;
    std::vector<int> count(edges.size() + 1, 0);
    for (const RootInput& in : inputs) ++count[static_cast<std::size_t>(SpeedBin(edges, in.speed))];
    for (std::size_t b = edges.size() + 1; b-- > 0;) {
      if (count[b] < min_windows_per_bin) {
        edges.erase(edges.begin() + static_cast<std::ptrdiff_t>(b > 0 ? b - 1 : 0));
        merged = true;
        break;
      }
    }
  }
  const int B = static_cast<int>(edges.size());  // bins 0..B
  // Columns: 1, the indicators of bins 1..B, s², w².
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, B + 3);
  for (Eigen::Index w = 0; w < n; ++w) {
    const RootInput& in = inputs[static_cast<std::size_t>(w)];
    A(w, 0) = 1.0;
    const int bin = SpeedBin(edges, in.speed);
    if (bin > 0) A(w, bin) = 1.0;
    A(w, B + 1) = in.speed * in.speed;
    A(w, B + 2) = in.yaw_rate * in.yaw_rate;
  }
  model.noise_a.resize(F, kNumRootComponents);
  model.noise_speed.resize(F, kNumRootComponents);
  model.noise_yaw_rate.resize(F, kNumRootComponents);
  model.noise_bin_edges = edges;
  model.noise_bin_a.assign(static_cast<std::size_t>(B),
                           Eigen::MatrixXd::Zero(F, kNumRootComponents));
  for (int g = 0; g < kNumRootComponents; ++g) {
    for (int k = 0; k < F; ++k) {
      const Eigen::VectorXd y = r2[g].col(k) - latent[g].col(k);
      // Start from the constant fit; then weights 1 / var² (Var[r²] = 2 var² for a Gaussian).
      // A floor on the variance in the weights keeps windows with an almost exact forecast
      // (a person at rest) from taking all the weight.
      const double floor = std::max(1e-3 * std::abs(y.mean()), 1e-12);
      Eigen::VectorXd c = Eigen::VectorXd::Zero(B + 3);
      c(0) = std::max(y.mean(), 1e-10);
      Eigen::VectorXd wts(n);
      for (int iter = 0; iter < 8; ++iter) {
        const Eigen::VectorXd var = (latent[g].col(k) + A * c).cwiseMax(floor);
        wts = var.array().square().inverse();
        c = SolveNonNegative(A, y, wts);
        c(0) = std::max(c(0), 1e-10);
      }
      model.noise_a(k, g) = c(0);
      for (int b = 1; b <= B; ++b) model.noise_bin_a[static_cast<std::size_t>(b - 1)](k, g) = c(b);
      model.noise_speed(k, g) = c(B + 1);
      model.noise_yaw_rate(k, g) = c(B + 2);
    }
  }
  return model;
}

}  // namespace foresight
