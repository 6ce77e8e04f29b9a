// Per-step calibration (calibration.h).
#include "foresight/predictor/calibration.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <span>

#include "foresight/predictor/error.h"
#include "foresight/predictor/forecast.h"
#include "foresight/predictor/kinematics.h"
#include "foresight/predictor/root_forecast.h"
#include "foresight/predictor/root_motion.h"
#include "foresight/predictor/root_trajectory.h"
#include "foresight/predictor/skeleton.h"

namespace foresight {
namespace {

/// The q-quantile of v's numbers (linear interpolation between order statistics; NaN, a joint
/// with nothing to cover, is left out); v is reordered and loses its NaNs.
double Quantile(std::vector<double>* v, double q) {
  std::erase_if(*v, [](double x) { return std::isnan(x); });
  FORESIGHT_THROW_UNLESS(!v->empty(), "no values for a quantile");
  const double pos = q * static_cast<double>(v->size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  std::nth_element(v->begin(), v->begin() + lo, v->end());
  const double a = (*v)[lo];
  if (lo + 1 >= v->size()) return a;
  const double b = *std::min_element(v->begin() + lo + 1, v->end());
  return a + (pos - lo) * (b - a);
}

/// The two-sided standard normal quantile of coverage c (1.96 for 0.95), by bisection on erf.
double NormalQuantile(double c) {
  double lo = 0.0, hi = 10.0;
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    (std::erf(mid / std::sqrt(2.0)) < c ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

// The level-quantile of |Z| for Z the mixture (weight w: N(0, a^2), else N(0, b^2)), by bisection.
double MixtureAbsQuantile(double w, double a, double b, double level) {
  auto cdf = [&](double q) {
    return w * std::erf(q / (a * std::sqrt(2.0))) + (1.0 - w) * std::erf(q / (b * std::sqrt(2.0)));
  };
  double lo = 0.0, hi = 10.0 * std::max(a, b);
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (cdf(mid) < level ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace

ScaleMixtureStep FitScaleMixture(std::vector<double> abs_z) {
  FORESIGHT_THROW_UNLESS(abs_z.size() >= 20, "FitScaleMixture needs at least 20 values, got " +
                                                 std::to_string(abs_z.size()));
  const double e50 = Quantile(&abs_z, 0.5), e80 = Quantile(&abs_z, 0.8),
               e95 = Quantile(&abs_z, 0.95);
  FORESIGHT_THROW_UNLESS(e50 > 0.0 && std::isfinite(e95), "FitScaleMixture: degenerate values");
  // For a weight w and ratio r = narrow / wide, the wide scale that puts the 95 % quantile at
  // e95 follows (quantiles scale with it); the 50 and 80 % quantiles are then matched in log.
  ScaleMixtureStep best;
  double best_error = std::numeric_limits<double>::infinity();
  auto consider = [&](double w, double r) {
    if (w < 0.0 || w > 1.0 || r <= 0.0 || r > 1.0) return;
    const double b = e95 / MixtureAbsQuantile(w, r, 1.0, 0.95);
    const double q50 = b * MixtureAbsQuantile(w, r, 1.0, 0.5);
    const double q80 = b * MixtureAbsQuantile(w, r, 1.0, 0.8);
    const double error = std::pow(std::log(q50 / e50), 2) + std::pow(std::log(q80 / e80), 2);
    if (error < best_error) {
      best_error = error;
      best = ScaleMixtureStep{w, r * b, b};
    }
  };
  for (int i = 0; i <= 50; ++i) {
    for (int j = 1; j <= 100; ++j) consider(0.02 * i, 0.01 * j);
  }
  const ScaleMixtureStep coarse = best;
  const double r0 = coarse.narrow / coarse.wide;
  for (int i = -10; i <= 10; ++i) {
    for (int j = -10; j <= 10; ++j) consider(coarse.weight + 0.002 * i, r0 + 0.001 * j);
  }
  return best;
}

double CalcBodyActivity(const Eigen::Ref<const Eigen::MatrixXd>& values) {
  FORESIGHT_THROW_UNLESS(values.rows() == 99 && values.cols() >= 2,
                         "CalcBodyActivity needs 99 x n archive frames with n >= 2, got " +
                             std::to_string(values.rows()) + " x " + std::to_string(values.cols()));
  constexpr double kFrameDt = 0.04;
  const Skeleton& skeleton = H36mSkeleton();
  const std::span<const int> joints = KeptJoints();
  Eigen::Matrix3Xd previous = CalcJointPositionsFromArchiveFrame(skeleton, values.col(0));
  double sum = 0.0;
  for (Eigen::Index i = 1; i < values.cols(); ++i) {
    const Eigen::Matrix3Xd p = CalcJointPositionsFromArchiveFrame(skeleton, values.col(i));
    for (int j : joints) sum += (p.col(j) - previous.col(j)).squaredNorm();
    previous = p;
  }
  const double n = static_cast<double>(joints.size()) * static_cast<double>(values.cols() - 1);
  return std::sqrt(sum / n) / kFrameDt;
}

std::string ActivityBinLabel(const ModelCalibration& calibration, int b) {
  const auto& e = calibration.activity_edges;
  FORESIGHT_THROW_UNLESS(b >= 0 && b <= static_cast<int>(e.size()),
                         "no activity bin " + std::to_string(b));
  char text[64];
  if (e.empty()) return "any";
  if (b == 0) {
    std::snprintf(text, sizeof(text), "< %.2f m/s", e[0]);
  } else if (b == static_cast<int>(e.size())) {
    std::snprintf(text, sizeof(text), ">= %.2f m/s", e.back());
  } else {
    std::snprintf(text, sizeof(text), "%.2f - %.2f m/s", e[b - 1], e[b]);
  }
  return text;
}

CalibrationWindows BuildCalibrationWindows(const MotionSet& motions_50hz, int H, int F,
                                           double start_from_fraction, int stride) {
  FORESIGHT_THROW_UNLESS(H >= 1 && F >= 1 && stride >= 1, "bad calibration window sizes");
  CalibrationWindows out;
  for (const Motion& m : motions_50hz.motions) {
    if (m.num_frames() < 2) continue;
    const RootTrajectory root = IntegrateRootTrajectory(m.values, 0, m.num_frames() - 1);
    const int T = (m.num_frames() + 1) / 2;
    for (int s = static_cast<int>(std::floor(start_from_fraction * T)); s + H + F <= T;
         s += stride) {
      Eigen::MatrixXd values(m.values.rows(), H + F);
      std::vector<Eigen::Isometry3d> poses(H + F);
      for (int i = 0; i < H + F; ++i) {
        values.col(i) = m.values.col(2 * (s + i));
        poses[i] = root.Pose(2 * (s + i));
      }
      out.values.push_back(std::move(values));
      out.X_AH.push_back(std::move(poses));
    }
  }
  return out;
}

namespace {

/// Per step k: |y - mean| / sd of every group (features) and |p - mean| / sigma_max of every
/// counted joint in the frame of the last observed root pose (positions), for model with its
/// own calibration applied (feature_scale in the forecast, position_scale on the occupancy).
struct CalibrationRatios {
  std::vector<std::vector<double>> feature, position;
  /// The same as position for the body occupancy alone against the body's own motion (the
  /// root's frame at each future frame): a frozen root's regions.
  std::vector<std::vector<double>> position_frozen;
  /// Per step: |p - mean| / sigma of every coordinate of the evaluation's 16 kept joints in the
  /// frame of each future frame's own root (P1's positions), from the body occupancy; not the
  /// hips' fixed coordinates (zero spread and zero error).
  std::vector<std::vector<double>> coordinate;
  std::vector<std::vector<int>> coordinate_bin;  ///< the activity bin of each coordinate's window
  std::vector<double> activity;  ///< per window (CalcBodyActivity of its observed frames)
  int num_joints = 0;            ///< position[k] holds num_joints values per window, in order
};

/// |error| / sigma of a joint's sphere; NaN for a joint without spread, which the skeleton fixes
/// in the frame measured (the hips and upper legs in the root's own frame): such a joint is
/// where it was forecast whatever the factor, so counting it would calibrate the other joints
/// below the level (3 of the simulation's 17 joints: 93.9 % instead of 95 %).
double Ratio(double error, double sigma) {
  return sigma > kFixedSpread ? error / sigma : std::numeric_limits<double>::quiet_NaN();
}

/// How many ratios lie within a limit, of those that are numbers (a NaN Ratio is not counted).
struct InsideCount {
  double inside = 0.0, counted = 0.0;
  void Add(double ratio, double limit) {
    if (std::isnan(ratio)) return;
    counted += 1.0;
    inside += ratio <= limit ? 1.0 : 0.0;
  }
  double Share() const { return inside / counted; }  ///< NaN if nothing was counted
};

CalibrationRatios CalcRatios(const PredictorModel& model, const CalibrationWindows& windows,
                             const CalibrationOptions& options, bool positions) {
  FORESIGHT_THROW_UNLESS(windows.size() > 0, "no calibration windows");
  const int H = model.window.num_input_frames, F = model.window.num_output_frames;
  const int G = model.norm.num_groups();
  std::vector<int> joints = options.joints;
  if (joints.empty()) {
    for (int j = 0; j < kNumJoints; ++j) joints.push_back(j);
  }
  const Eigen::Vector3d up = Eigen::Vector3d::UnitY();
  const MotionPredictor predictor(model);
  std::optional<RootForecaster> root;
  if (model.root.has_value()) root.emplace(*model.root);
  RootMotionOptions cv;
  cv.up = up;
  cv.acceleration_sd = options.root_acceleration_sd;
  const Skeleton& skeleton = H36mSkeleton();
  CalibrationRatios out;
  out.feature.resize(F);
  out.position.resize(F);
  out.coordinate.resize(F);
  out.coordinate_bin.resize(F);
  out.position_frozen.resize(F);
  out.num_joints = static_cast<int>(joints.size());
  for (std::size_t w = 0; w < windows.size(); ++w) {
    const Eigen::MatrixXd& v = windows.values[w];
    const std::vector<Eigen::Isometry3d>& X = windows.X_AH[w];
    FORESIGHT_THROW_UNLESS(v.cols() == H + F && static_cast<int>(X.size()) == H + F,
                           "calibration window of the wrong length");
    const Forecast f = predictor.CalcForecast(v.leftCols(H));
    const Eigen::MatrixXd truth = EncodeFeatures(model.norm.representation, v.rightCols(F));
    const Eigen::MatrixXd var = f.CalcMarginalVariance();
    for (int g = 0; g < G; ++g) {
      for (int k = 0; k < F; ++k) {
        const double e = truth(model.norm.active[g], k) - f.mean(k, g);
        out.feature[k].push_back(std::abs(e) / std::sqrt(var(k, g)));
      }
    }
    out.activity.push_back(CalcBodyActivity(v.leftCols(H)));
    if (!positions) continue;
    const int bin = model.calibration.ActivityBin(out.activity.back());
    const std::span<const double> position_scale =
        model.calibration.PositionScale(out.activity.back());
    const std::span<const double> frozen_scale =
        model.calibration.PositionScale(out.activity.back(), true);
    SamplingOptions sampling;
    sampling.num_samples = options.num_samples;
    sampling.seed = options.seed + w;
    const Occupancy occ_H = options.linearized ? predictor.CalcOccupancyLinearized(f, v.col(H - 1))
                                               : predictor.CalcOccupancy(f, v.col(H - 1), sampling);
    const std::span<const Eigen::Isometry3d> past(X.data(), H);
    const Occupancy occ_A =
        root ? ApplyRootForecast(occ_H, root->CalcForecast(past, up), X[H - 1], up)
             : ApplyRootMotion(occ_H, past, cv);
    for (int k = 1; k <= F; ++k) {
      const double scale =
          k <= static_cast<int>(position_scale.size()) ? position_scale[k - 1] : 1.0;
      const Eigen::Matrix3Xd p_HJ = CalcJointPositionsFromArchiveFrame(skeleton, v.col(H - 1 + k));
      const Eigen::Matrix3Xd p_AJ =
          (X[H - 1 + k].linear() * p_HJ).colwise() + X[H - 1 + k].translation();
      const double frozen = k <= static_cast<int>(frozen_scale.size()) ? frozen_scale[k - 1] : 1.0;
      for (int j : joints) {
        const double e = (p_AJ.col(j) - occ_A.mean_p_HJ[k].col(j)).norm();
        const double sigma = scale * occ_A.sigma_p_HJ[k].col(j).maxCoeff();
        out.position[k - 1].push_back(Ratio(e, sigma));
        const double e_H = (p_HJ.col(j) - occ_H.mean_p_HJ[k].col(j)).norm();
        const double sigma_H = frozen * occ_H.sigma_p_HJ[k].col(j).maxCoeff();
        out.position_frozen[k - 1].push_back(Ratio(e_H, sigma_H));
      }
      for (int j : KeptJoints()) {
        for (int c = 0; c < 3; ++c) {
          const double sigma = occ_H.sigma_p_HJ[k](c, j);
          if (!(sigma > kFixedSpread)) continue;  // the hips sit at fixed points
          out.coordinate[k - 1].push_back(std::abs(p_HJ(c, j) - occ_H.mean_p_HJ[k](c, j)) / sigma);
          out.coordinate_bin[k - 1].push_back(bin);
        }
      }
    }
  }
  return out;
}

/// Appends every ratio of `from` to `to` (windows in fold order).
void AppendRatios(CalibrationRatios&& from, CalibrationRatios* to) {
  auto append = [](std::vector<std::vector<double>>& src, std::vector<std::vector<double>>* dst) {
    if (dst->empty()) dst->resize(src.size());
    FORESIGHT_THROW_UNLESS(dst->size() == src.size(), "calibration folds of different horizons");
    for (std::size_t k = 0; k < src.size(); ++k) {
      (*dst)[k].insert((*dst)[k].end(), src[k].begin(), src[k].end());
    }
  };
  append(from.feature, &to->feature);
  append(from.position, &to->position);
  append(from.position_frozen, &to->position_frozen);
  append(from.coordinate, &to->coordinate);
  if (to->coordinate_bin.empty()) to->coordinate_bin.resize(from.coordinate_bin.size());
  for (std::size_t k = 0; k < from.coordinate_bin.size(); ++k) {
    to->coordinate_bin[k].insert(to->coordinate_bin[k].end(), from.coordinate_bin[k].begin(),
                                 from.coordinate_bin[k].end());
  }
  to->activity.insert(to->activity.end(), from.activity.begin(), from.activity.end());
  to->num_joints = from.num_joints;
}

CalibrationRatios CalcPooledRatios(std::span<const PredictorModel> models,
                                   std::span<const CalibrationFold> folds,
                                   const CalibrationOptions& options, bool positions) {
  CalibrationRatios pooled;
  for (std::size_t i = 0; i < folds.size(); ++i) {
    AppendRatios(CalcRatios(models[i], *folds[i].windows, options, positions), &pooled);
  }
  return pooled;
}

}  // namespace

ModelCalibration FitModelCalibration(const PredictorModel& model, const CalibrationWindows& windows,
                                     const CalibrationOptions& options) {
  const CalibrationFold fold{&model, &windows};
  return FitModelCalibration(std::span<const CalibrationFold>(&fold, 1), options);
}

ModelCalibration FitModelCalibration(std::span<const CalibrationFold> folds,
                                     const CalibrationOptions& options) {
  FORESIGHT_THROW_UNLESS(!folds.empty(), "no calibration folds");
  std::vector<PredictorModel> models;
  std::size_t num_windows = 0;
  for (const CalibrationFold& fold : folds) {
    FORESIGHT_THROW_UNLESS(fold.model != nullptr && fold.windows != nullptr,
                           "a calibration fold without its model or windows");
    FORESIGHT_THROW_UNLESS(
        fold.model->window.num_input_frames == folds[0].model->window.num_input_frames &&
            fold.model->window.num_output_frames == folds[0].model->window.num_output_frames,
        "calibration folds' models have different window sizes");
    models.push_back(*fold.model);
    models.back().calibration = {};
    num_windows += fold.windows->size();
  }
  const int F = models[0].window.num_output_frames;
  ModelCalibration out;
  // Features first; the positions are then calibrated on the calibrated features.
  CalibrationRatios r = CalcPooledRatios(models, folds, options, false);
  const double q = NormalQuantile(options.coverage);
  // The bins' edges, for ActivityBin, at the quantiles of the windows' activity.
  FORESIGHT_THROW_UNLESS(options.activity_bins >= 1, "activity_bins must be >= 1");
  for (int b = 1; b < options.activity_bins; ++b) {
    std::vector<double> a = r.activity;
    const double edge = Quantile(&a, static_cast<double>(b) / options.activity_bins);
    // Ties (a still clip repeated) would make an empty bin: keep the edges increasing.
    if (out.activity_edges.empty() || edge > out.activity_edges.back())
      out.activity_edges.push_back(edge);
  }
  const bool binned = !out.activity_edges.empty();
  const std::size_t B = out.activity_edges.size() + 1;
  auto bins_of = [&](const std::vector<double>& activity) {
    std::vector<int> bin(activity.size());
    for (std::size_t w = 0; w < activity.size(); ++w) {
      bin[w] = static_cast<int>(
          std::upper_bound(out.activity_edges.begin(), out.activity_edges.end(), activity[w]) -
          out.activity_edges.begin());
    }
    return bin;
  };
  // Per bin (B x F): the quantile of the ratios of the bin's windows (n per window) over limit.
  auto fit_bins = [&](const std::vector<std::vector<double>>& ratios, std::ptrdiff_t n,
                      const std::vector<int>& bin_of, double limit) {
    std::vector<std::vector<double>> factors(B);
    std::vector<std::vector<double>> by_bin(B);
    for (int k = 0; k < F; ++k) {
      for (auto& bin : by_bin) bin.clear();
      for (std::size_t w = 0; w < bin_of.size(); ++w) {
        const auto first = ratios[k].begin() + static_cast<std::ptrdiff_t>(w) * n;
        by_bin[bin_of[w]].insert(by_bin[bin_of[w]].end(), first, first + n);
      }
      for (std::size_t b = 0; b < B; ++b) {
        factors[b].push_back(Quantile(&by_bin[b], options.coverage) / limit);
      }
    }
    return factors;
  };
  // The bins before the pooled factors: Quantile reorders the ratios of a step.
  if (binned && options.activity_features) {
    out.activity_feature_scale =
        fit_bins(r.feature, models[0].norm.num_groups(), bins_of(r.activity), q);
  }
  for (int k = 0; k < F; ++k)
    out.feature_scale.push_back(Quantile(&r.feature[k], options.coverage) / q);
  for (PredictorModel& m : models) {
    m.calibration.feature_scale = out.feature_scale;
    // Edges without a table of theirs would be an invalid model.
    if (!out.activity_feature_scale.empty()) m.calibration.activity_edges = out.activity_edges;
    m.calibration.activity_feature_scale = out.activity_feature_scale;
  }
  r = CalcPooledRatios(models, folds, options, true);
  if (binned) {
    const std::vector<int> bin_of = bins_of(r.activity);
    out.activity_position_scale = fit_bins(r.position, r.num_joints, bin_of, options.kappa);
    if (options.frozen_root) {
      out.frozen_activity_position_scale =
          fit_bins(r.position_frozen, r.num_joints, bin_of, options.kappa);
    }
  }
  // Pooled (F): over every window, only widening if options.widen_only.
  auto fit_pooled = [&](std::vector<std::vector<double>>* ratios) {
    std::vector<double> factors;
    for (int k = 0; k < F; ++k) {
      const double scale = Quantile(&(*ratios)[k], options.coverage) / options.kappa;
      factors.push_back(options.widen_only ? std::max(1.0, scale) : scale);
    }
    return factors;
  };
  if (options.frozen_root) out.frozen_position_scale = fit_pooled(&r.position_frozen);
  out.position_scale = fit_pooled(&r.position);
  if (options.scale_mixture) {
    // On the calibrated features' positions; the spheres above are Gaussian (linearised).
    auto add = [](ScaleMixture* m, const ScaleMixtureStep& s) {
      m->weight.push_back(s.weight);
      m->narrow.push_back(s.narrow);
      m->wide.push_back(s.wide);
    };
    if (binned && options.activity_features) out.activity_scale_mixture.resize(B);
    for (int k = 0; k < F; ++k) {
      if (!out.activity_scale_mixture.empty()) {
        std::vector<std::vector<double>> by_bin(B);
        for (std::size_t i = 0; i < r.coordinate[k].size(); ++i) {
          by_bin[r.coordinate_bin[k][i]].push_back(r.coordinate[k][i]);
        }
        for (std::size_t b = 0; b < B; ++b) {
          add(&out.activity_scale_mixture[b], FitScaleMixture(std::move(by_bin[b])));
        }
      }
      add(&out.scale_mixture, FitScaleMixture(std::move(r.coordinate[k])));
    }
  }
  out.fitted_on = std::to_string(num_windows) + " held-out windows";
  return out;
}

CalibrationCoverage CalcCalibrationCoverage(const PredictorModel& model,
                                            const CalibrationWindows& windows,
                                            const CalibrationOptions& options) {
  const CalibrationRatios r = CalcRatios(model, windows, options, true);
  const double q = NormalQuantile(options.coverage);
  CalibrationCoverage out;
  auto share = [](const std::vector<double>& v, double limit) {
    InsideCount c;
    for (double x : v) c.Add(x, limit);
    return c.Share();
  };
  for (std::size_t k = 0; k < r.feature.size(); ++k) {
    out.feature.push_back(share(r.feature[k], q));
    out.position.push_back(share(r.position[k], options.kappa));
    out.position_frozen.push_back(share(r.position_frozen[k], options.kappa));
  }
  const int J = r.num_joints;
  const std::size_t W = r.activity.size();
  out.position_by_joint.assign(J, {});
  out.position_frozen_by_joint.assign(J, {});
  for (std::size_t k = 0; k < r.position.size(); ++k) {
    for (int j = 0; j < J; ++j) {
      InsideCount applied, frozen;
      for (std::size_t w = 0; w < W; ++w) {
        applied.Add(r.position[k][w * J + j], options.kappa);
        frozen.Add(r.position_frozen[k][w * J + j], options.kappa);
      }
      out.position_by_joint[j].push_back(applied.Share());
      out.position_frozen_by_joint[j].push_back(frozen.Share());
    }
  }
  const std::size_t B = model.calibration.activity_position_scale.size();
  if (B == 0) return out;
  out.position_by_activity.assign(B, {});
  for (std::size_t k = 0; k < r.position.size(); ++k) {
    std::vector<InsideCount> by_bin(B);
    for (std::size_t w = 0; w < W; ++w) {
      const int b = model.calibration.ActivityBin(r.activity[w]);
      if (b < 0) continue;
      for (int j = 0; j < J; ++j) by_bin[b].Add(r.position[k][w * J + j], options.kappa);
    }
    for (std::size_t b = 0; b < B; ++b) {
      out.position_by_activity[b].push_back(by_bin[b].counted > 0 ? by_bin[b].Share() : 0.0);
    }
  }
  return out;
}

}  // namespace foresight
