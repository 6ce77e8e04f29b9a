// EvaluateP1 / EvaluateP2 and the forecasters (evaluation.md 6 and 7).
#include <algorithm>
#include <array>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "eval/eval_internal.h"
#include "foresight/predictor/error.h"
#include "foresight/predictor/evaluation.h"
#include "foresight/predictor/kinematics.h"
#include "foresight/predictor/random.h"
#include "foresight/predictor/rotation.h"
#include "foresight/predictor/skeleton.h"

namespace foresight {

namespace internal {

SelectionInfo MakeSelectionInfo(const MotionSet& test_set, const TestWindowSelection& selection,
                                int num_windows) {
  SelectionInfo info;
  info.num_windows = num_windows;
  info.num_windows_selected = selection.num_windows();
  for (const auto& id : test_set.missing) info.missing_files.push_back(id.ToString());
  for (const auto& id : test_set.excluded) info.excluded_files.push_back(id.ToString());
  info.actions = selection.actions;
  for (const auto& [action, reason] : selection.skipped_actions) {
    info.skipped_actions.push_back(action + ": " + reason);
  }
  info.num_input_frames = selection.window.num_input_frames;
  info.num_output_frames = selection.window.num_output_frames;
  info.stride = selection.window.stride;
  return info;
}

}  // namespace internal

namespace {

using internal::Clock;
using internal::MakeSelectionInfo;
using internal::ParallelOverWindows;
using internal::SecondsSince;

void CheckPast(const Eigen::Ref<const Eigen::MatrixXd>& past, int min_frames) {
  FORESIGHT_THROW_UNLESS(past.rows() == kArchiveValuesPerFrame && past.cols() >= min_frames,
                         "past is " + std::to_string(past.rows()) + " x " +
                             std::to_string(past.cols()) +
                             ", expected 99 x >= " + std::to_string(min_frames));
}

// The GP forecasters' shared first step: the model's forecast from the last H frames of past,
// for a protocol that needs num_output_frames future frames.
Forecast ForecastWindow(const MotionPredictor& predictor,
                        const Eigen::Ref<const Eigen::MatrixXd>& past, int num_output_frames) {
  const int H = predictor.num_input_frames();
  CheckPast(past, H);
  FORESIGHT_THROW_UNLESS(num_output_frames == predictor.num_output_frames(),
                         "the model forecasts " + std::to_string(predictor.num_output_frames()) +
                             " frames, the protocol needs " + std::to_string(num_output_frames));
  return predictor.CalcForecast(past.rightCols(H));
}

// Draws options.num_samples (or 1) futures in blocks of options.sample_batch; block b has its own
// seed, so memory stays bounded and the result does not depend on threads.
template <typename Consume>
void DrawInBatches(const Forecaster& method, const Eigen::Ref<const Eigen::MatrixXd>& past,
                   int num_frames, int num_samples, int batch, std::uint64_t seed,
                   Consume&& consume) {
  for (int first = 0, b = 0; first < num_samples; first += batch, ++b) {
    const int n = std::min(batch, num_samples - first);
    consume(first, method.SampleFutures(past, num_frames, n, SplitMix64(seed + b)));
  }
}

// The preconditions both protocols share.
void CheckEvaluationInputs(const ForecasterList& methods, const TestWindowSelection& selection,
                           const EvaluationOptions& options) {
  std::string problem;
  FORESIGHT_THROW_UNLESS(options.IsValid(&problem), problem);
  FORESIGHT_THROW_UNLESS(!methods.empty(), "no methods");
  FORESIGHT_THROW_UNLESS(selection.num_windows() > 0, "the selection has no windows");
}

// Each method's identity beside its finalised accumulator.
template <typename Summary, typename Accumulator>
ProtocolResult<Summary> CollectResults(const ForecasterList& methods,
                                       const std::vector<int>& num_samples,
                                       const std::vector<Accumulator>& totals,
                                       SelectionInfo selection, Clock::time_point start) {
  ProtocolResult<Summary> result;
  result.selection = std::move(selection);
  for (std::size_t m = 0; m < methods.size(); ++m) {
    MethodResult<Summary> r;
    r.name = methods[m]->name();
    r.description = methods[m]->description();
    r.deterministic = methods[m]->deterministic();
    r.num_samples = num_samples[m];
    r.summary = totals[m].Finalize();
    result.methods.push_back(std::move(r));
  }
  result.wall_seconds = SecondsSince(start);
  return result;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Forecasters

GpForecaster::GpForecaster(std::shared_ptr<const MotionPredictor> predictor, SamplingMode mode)
    : predictor_(std::move(predictor)), mode_(mode) {
  FORESIGHT_THROW_UNLESS(predictor_ != nullptr, "null predictor");
}

std::string GpForecaster::name() const { return "gp_" + SamplingModeToString(mode_); }

std::string GpForecaster::description() const {
  return mode_ == SamplingMode::kCoherent
             ? "GP, temporally coherent samples (full F x F covariance per group)"
             : "GP, independent samples per step (the paper's sampler)";
}

Representation GpForecaster::representation() const {
  return predictor_->model().norm.representation;
}

std::vector<Eigen::MatrixXd> GpForecaster::SampleFutures(
    const Eigen::Ref<const Eigen::MatrixXd>& past, int num_output_frames, int num_samples,
    std::uint64_t seed) const {
  const Forecast forecast = ForecastWindow(*predictor_, past, num_output_frames);
  return predictor_->SampleFeatures(forecast, SamplingOptions{num_samples, mode_, seed});
}

PositionSamples GpForecaster::SampleKeptPositions(const Eigen::Ref<const Eigen::MatrixXd>& past,
                                                  int num_output_frames, int num_samples,
                                                  std::uint64_t seed, int /*batch*/) const {
  const Forecast forecast = ForecastWindow(*predictor_, past, num_output_frames);
  PositionSamples x(num_samples, num_output_frames, kNumKeptPositions);
  predictor_->SampleJointPositions(forecast, SamplingOptions{num_samples, mode_, seed},
                                   KeptJoints(), std::span<double>(x.data(), x.size()));
  return x;
}

GpMeanForecaster::GpMeanForecaster(std::shared_ptr<const MotionPredictor> predictor)
    : predictor_(std::move(predictor)) {
  FORESIGHT_THROW_UNLESS(predictor_ != nullptr, "null predictor");
}

std::string GpMeanForecaster::description() const {
  return "GP predictive mean as a point forecast (no sampling)";
}

Representation GpMeanForecaster::representation() const {
  return predictor_->model().norm.representation;
}

std::vector<Eigen::MatrixXd> GpMeanForecaster::SampleFutures(
    const Eigen::Ref<const Eigen::MatrixXd>& past, int num_output_frames, int num_samples,
    std::uint64_t /*seed*/) const {
  const Forecast forecast = ForecastWindow(*predictor_, past, num_output_frames);
  const FeatureNormalization& norm = predictor_->model().norm;
  Eigen::MatrixXd features = norm.feature_mean.replicate(1, num_output_frames);
  for (int g = 0; g < norm.num_groups(); ++g) {
    features.row(norm.active[g]) = forecast.mean.col(g).transpose();
  }
  return std::vector<Eigen::MatrixXd>(num_samples, features);
}

std::string ZeroVelocityForecaster::description() const {
  return "zero velocity: repeat the last observed frame";
}

std::vector<Eigen::MatrixXd> ZeroVelocityForecaster::SampleFutures(
    const Eigen::Ref<const Eigen::MatrixXd>& past, int num_output_frames, int num_samples,
    std::uint64_t /*seed*/) const {
  CheckPast(past, 1);
  FORESIGHT_THROW_UNLESS(num_output_frames >= 1 && num_samples >= 1, "empty request");
  const Eigen::MatrixXd last = EncodeFeatures(rep_, past.rightCols(1));
  return std::vector<Eigen::MatrixXd>(num_samples, last.replicate(1, num_output_frames));
}

std::string ConstantVelocityForecaster::description() const {
  return "constant velocity in " + RepresentationToString(rep_) +
         " feature space: f(k) = f_H + k (f_H - f_H-1), decoded per joint";
}

std::vector<Eigen::MatrixXd> ConstantVelocityForecaster::SampleFutures(
    const Eigen::Ref<const Eigen::MatrixXd>& past, int num_output_frames, int num_samples,
    std::uint64_t /*seed*/) const {
  CheckPast(past, 2);
  FORESIGHT_THROW_UNLESS(num_output_frames >= 1 && num_samples >= 1, "empty request");
  const Eigen::MatrixXd f = EncodeFeatures(rep_, past.rightCols(2));
  const Eigen::VectorXd velocity = f.col(1) - f.col(0);
  Eigen::MatrixXd future(f.rows(), num_output_frames);
  for (int k = 1; k <= num_output_frames; ++k) future.col(k - 1) = f.col(1) + k * velocity;
  return std::vector<Eigen::MatrixXd>(num_samples, future);
}

ForecasterList MakeP1Forecasters(std::shared_ptr<const MotionPredictor> predictor) {
  const Representation rep = predictor->model().norm.representation;
  return {std::make_shared<GpForecaster>(predictor, SamplingMode::kCoherent),
          std::make_shared<GpForecaster>(predictor, SamplingMode::kIndependent),
          std::make_shared<ZeroVelocityForecaster>(rep),
          std::make_shared<ConstantVelocityForecaster>(rep)};
}

ForecasterList MakeP2Forecasters(std::shared_ptr<const MotionPredictor> predictor) {
  const Representation rep = predictor->model().norm.representation;
  return {std::make_shared<GpForecaster>(predictor, SamplingMode::kCoherent),
          std::make_shared<GpForecaster>(predictor, SamplingMode::kIndependent),
          std::make_shared<GpMeanForecaster>(predictor),
          std::make_shared<ZeroVelocityForecaster>(rep),
          std::make_shared<ConstantVelocityForecaster>(rep)};
}

// ---------------------------------------------------------------------------------------------
// Options, seeds, conversions

bool EvaluationOptions::IsValid(std::string* error) const {
  std::string problem;
  if (num_samples < 2) {
    problem = "EvaluationOptions::num_samples = " + std::to_string(num_samples) + "; must be >= 2";
  } else if (num_stochastic_samples < 1 || num_stochastic_samples > num_samples) {
    problem =
        "EvaluationOptions::num_stochastic_samples = " + std::to_string(num_stochastic_samples) +
        "; must be in [1, num_samples = " + std::to_string(num_samples) + "]";
  } else if (num_threads < 1) {
    problem = "EvaluationOptions::num_threads = " + std::to_string(num_threads) + "; must be >= 1";
  } else if (max_windows < 0) {
    problem = "EvaluationOptions::max_windows = " + std::to_string(max_windows) + "; must be >= 0";
  } else if (sample_batch < 1) {
    problem =
        "EvaluationOptions::sample_batch = " + std::to_string(sample_batch) + "; must be >= 1";
  }
  if (error != nullptr) *error = problem;
  return problem.empty();
}

std::uint64_t DeriveWindowSeed(std::uint64_t base, int window, int method) {
  std::uint64_t s = SplitMix64(base);
  s = SplitMix64(s ^ static_cast<std::uint64_t>(window));
  return SplitMix64(s ^ (static_cast<std::uint64_t>(method) << 40));
}

PositionTrajectory TruePositions(const Eigen::Ref<const Eigen::MatrixXd>& truth_values) {
  FORESIGHT_THROW_UNLESS(truth_values.rows() == kArchiveValuesPerFrame, "truth is not 99 x F");
  const Skeleton& skeleton = H36mSkeleton();
  const auto kept = KeptJoints();
  const int F = static_cast<int>(truth_values.cols()), J = static_cast<int>(kept.size());
  PositionTrajectory out(F, J);
  for (int t = 0; t < F; ++t) {
    const Eigen::Matrix3Xd p_HJ = CalcJointPositionsFromArchiveFrame(skeleton, truth_values.col(t));
    for (int j = 0; j < J; ++j) {
      for (int c = 0; c < 3; ++c) out(t, j, c) = p_HJ(c, kept[j]);
    }
  }
  return out;
}

PositionSamples FeaturesToPositions(Representation rep,
                                    const std::vector<Eigen::MatrixXd>& samples) {
  FORESIGHT_THROW_UNLESS(!samples.empty(), "no samples");
  const Skeleton& skeleton = H36mSkeleton();
  const auto kept = KeptJoints();
  const int N = static_cast<int>(samples.size()), F = static_cast<int>(samples[0].cols());
  const int J = static_cast<int>(kept.size());
  // The same FK as CalcJointPositionsFromFeatures (root rotation identity, static joints
  // identity), without its per-frame allocations, and only up to the last kept joint: this
  // runs 50 000 times per window of P1.
  std::array<bool, kNumJoints> is_static{};
  for (const int j : StaticJoints()) is_static[j] = true;
  const int last = *std::max_element(kept.begin(), kept.end());
  std::array<Eigen::Matrix3d, kNumJoints> R_HJ;
  std::array<Eigen::Vector3d, kNumJoints> p_HJ;
  PositionSamples out(N, F, J);
  for (int n = 0; n < N; ++n) {
    FORESIGHT_THROW_UNLESS(samples[n].cols() == F && samples[n].rows() == NumFeatures(rep),
                           "sample " + std::to_string(n) + " has the wrong shape");
    for (int t = 0; t < F; ++t) {
      const double* f = samples[n].col(t).data();
      R_HJ[0].setIdentity();
      p_HJ[0].setZero();
      for (int j = 1; j <= last; ++j) {
        const int p = skeleton.parent[j];
        p_HJ[j] = p_HJ[p] + R_HJ[p] * skeleton.p_PJ.col(j);
        if (is_static[j]) {
          R_HJ[j] = R_HJ[p];
        } else {
          R_HJ[j] = R_HJ[p] * DecodeRotation(rep, f + FeatureIndex(rep, j, 0));
        }
      }
      for (int j = 0; j < J; ++j) {
        for (int c = 0; c < 3; ++c) out(n, t, j, c) = p_HJ[kept[j]](c);
      }
    }
  }
  return out;
}

PositionSamples Forecaster::SampleKeptPositions(const Eigen::Ref<const Eigen::MatrixXd>& past,
                                                int num_output_frames, int num_samples,
                                                std::uint64_t seed, int batch) const {
  FORESIGHT_THROW_UNLESS(batch >= 1, "batch must be >= 1");
  PositionSamples x(num_samples, num_output_frames, kNumKeptPositions);
  const std::size_t per_sample =
      static_cast<std::size_t>(num_output_frames) * kNumKeptPositions * 3;
  DrawInBatches(*this, past, num_output_frames, num_samples, batch, seed,
                [&](int first, const std::vector<Eigen::MatrixXd>& features) {
                  const PositionSamples p = FeaturesToPositions(representation(), features);
                  std::copy(p.data(), p.data() + p.size(), x.data() + first * per_sample);
                });
  return x;
}

Eigen::VectorXd CalcP2WindowError(const Eigen::Ref<const Eigen::MatrixXd>& truth_values,
                                  std::span<const Eigen::Matrix3d> R_PJ_predicted) {
  FORESIGHT_THROW_UNLESS(truth_values.rows() == kArchiveValuesPerFrame, "truth is not 99 x F");
  const int F = static_cast<int>(truth_values.cols());
  std::vector<Eigen::Matrix3d> truth(static_cast<std::size_t>(F) * kNumJoints);
  for (int t = 0; t < F; ++t) {
    for (int j = 0; j < kNumJoints; ++j) {
      truth[t * kNumJoints + j] = ExpmapToRotation(truth_values.col(t).segment<3>(3 + 3 * j));
    }
  }
  return CalcEulerAngleErrors(truth, R_PJ_predicted, F);
}

// ---------------------------------------------------------------------------------------------
// P1

P1Result EvaluateP1(const ForecasterList& methods, const MotionSet& test_set,
                    const TestWindowSelection& selection, const EvaluationOptions& options) {
  CheckEvaluationInputs(methods, selection, options);
  const Clock::time_point start = Clock::now();
  const WindowOptions shape = selection.window;
  const int H = shape.num_input_frames, F = shape.num_output_frames;
  const int W = options.max_windows > 0 ? std::min(options.max_windows, selection.num_windows())
                                        : selection.num_windows();
  const int M = static_cast<int>(methods.size());

  std::vector<ProbabilisticMetricsOptions> metric_options(M);
  std::vector<int> num_samples(M);
  for (int m = 0; m < M; ++m) {
    ProbabilisticMetricsOptions& o = metric_options[m];
    o.horizons_frames.clear();
    for (const int h : {25, 50}) {
      if (h <= F) o.horizons_frames.push_back(h);
    }
    if (o.horizons_frames.empty()) o.horizons_frames.push_back(F);
    o.trajectory.upsample = options.upsample;
    if (methods[m]->deterministic()) {
      num_samples[m] = 1;
      o.compute_kde_nll = false;
      o.compute_coverage = false;
      o.crps_num_samples = 1;
      o.trajectory.num_samples = 1;
    } else {
      num_samples[m] = options.num_samples;
      o.crps_num_samples = options.num_stochastic_samples;
      o.trajectory.num_samples = options.num_stochastic_samples;
    }
  }

  using State = std::vector<ProbabilisticMetricsAccumulator>;
  State totals;
  for (int m = 0; m < M; ++m) totals.emplace_back(metric_options[m]);
  ParallelOverWindows<State>(
      W, options,
      [&] {
        State s;
        for (int m = 0; m < M; ++m) s.emplace_back(metric_options[m]);
        return s;
      },
      [&](int w, State* state) {
        const WindowRef& ref = selection.windows[w];
        const Eigen::MatrixXd& values = test_set.motions.at(ref.sequence).values;
        const Eigen::MatrixXd past = values.middleCols(ref.start, H);
        const PositionTrajectory truth = TruePositions(TrueFutureValues(test_set, ref, shape));
        for (int m = 0; m < M; ++m) {
          const PositionSamples x = methods[m]->SampleKeptPositions(
              past, F, num_samples[m], DeriveWindowSeed(options.seed, w, m), options.sample_batch);
          (*state)[m].AddWindow(w, selection.ids[w].action, x, truth);
        }
      },
      [&](const State& state) {
        for (int m = 0; m < M; ++m) totals[m].Merge(state[m]);
      });

  return CollectResults<ProbabilisticMetricsSummary>(
      methods, num_samples, totals, MakeSelectionInfo(test_set, selection, W), start);
}

// ---------------------------------------------------------------------------------------------
// P2

P2Result EvaluateP2(const ForecasterList& methods, const MotionSet& test_set,
                    const TestWindowSelection& selection, const EvaluationOptions& options) {
  CheckEvaluationInputs(methods, selection, options);
  const Clock::time_point start = Clock::now();
  const WindowOptions shape = selection.window;
  const int H = shape.num_input_frames, F = shape.num_output_frames;
  const int M = static_cast<int>(methods.size());

  // The first max_windows windows of each action, in selection order.
  std::vector<int> evaluated;
  {
    std::map<std::string, int> per_action;
    for (int w = 0; w < selection.num_windows(); ++w) {
      int& n = per_action[selection.ids[w].action];
      if (options.max_windows == 0 || n < options.max_windows) {
        evaluated.push_back(w);
        ++n;
      }
    }
  }
  const int W = static_cast<int>(evaluated.size());

  using State = std::vector<MeanAngleErrorAccumulator>;
  State totals(M);
  ParallelOverWindows<State>(
      W, options, [&] { return State(M); },
      [&](int i, State* state) {
        const int w = evaluated[i];
        const WindowRef& ref = selection.windows[w];
        const Eigen::MatrixXd& values = test_set.motions.at(ref.sequence).values;
        const Eigen::MatrixXd past = values.middleCols(ref.start, H);
        const Eigen::MatrixXd truth = TrueFutureValues(test_set, ref, shape);
        const std::size_t P = static_cast<std::size_t>(F) * kNumJoints;
        for (int m = 0; m < M; ++m) {
          const Forecaster& method = *methods[m];
          const int N = method.deterministic() ? 1 : options.num_samples;
          std::vector<Eigen::Matrix3d> R(N * P);
          DrawInBatches(method, past, F, N, options.sample_batch,
                        DeriveWindowSeed(options.seed, w, m),
                        [&](int first, const std::vector<Eigen::MatrixXd>& features) {
                          for (std::size_t n = 0; n < features.size(); ++n) {
                            for (int t = 0; t < F; ++t) {
                              const std::vector<Eigen::Matrix3d> R_PJ =
                                  DecodeJointRotations(method.representation(), features[n].col(t));
                              std::copy(R_PJ.begin(), R_PJ.end(),
                                        R.begin() + (first + n) * P + t * kNumJoints);
                            }
                          }
                        });
          const std::vector<Eigen::Matrix3d> mean = CalcChordalMeanRotations(R, N);
          (*state)[m].Add(w, selection.ids[w].action, CalcP2WindowError(truth, mean));
        }
      },
      [&](const State& state) {
        for (int m = 0; m < M; ++m) totals[m].Merge(state[m]);
      });

  std::vector<int> num_samples(M);
  for (int m = 0; m < M; ++m)
    num_samples[m] = methods[m]->deterministic() ? 1 : options.num_samples;
  return CollectResults<MeanAngleErrorSummary>(methods, num_samples, totals,
                                               MakeSelectionInfo(test_set, selection, W), start);
}

// ---------------------------------------------------------------------------------------------
// Efficiency

EfficiencyNumbers MeasureEfficiency(const MotionPredictor& predictor,
                                    const Eigen::Ref<const Eigen::MatrixXd>& past,
                                    int forecast_repeats, int positions_repeats) {
  FORESIGHT_THROW_UNLESS(forecast_repeats >= 1 && positions_repeats >= 1, "repeats must be >= 1");
  auto median_ms = [](std::vector<double> t) {
    std::sort(t.begin(), t.end());
    const std::size_t n = t.size();
    return 1e3 * (n % 2 == 1 ? t[n / 2] : 0.5 * (t[n / 2 - 1] + t[n / 2]));
  };
  EfficiencyNumbers e;
  e.num_parameters = static_cast<long>(predictor.model().params.data().size());
  e.num_parameters_gpytorch = static_cast<long>(predictor.model().params.CountGpytorchParameters());
  e.forecast_repeats = forecast_repeats;
  e.positions_repeats = positions_repeats;
  const Eigen::MatrixXd window = past.rightCols(predictor.num_input_frames());
  std::vector<double> times;
  Forecast forecast;
  for (int i = 0; i < forecast_repeats; ++i) {
    const Clock::time_point t0 = Clock::now();
    forecast = predictor.CalcForecast(window);
    times.push_back(SecondsSince(t0));
  }
  e.forecast_latency_ms = median_ms(times);
  const Representation rep = predictor.model().norm.representation;
  for (const int n : {50, 1000}) {
    times.clear();
    for (int i = 0; i < positions_repeats; ++i) {
      const Clock::time_point t0 = Clock::now();
      const PositionSamples p = FeaturesToPositions(
          rep, predictor.SampleFeatures(forecast, SamplingOptions{n, SamplingMode::kCoherent,
                                                                  static_cast<std::uint64_t>(i)}));
      times.push_back(SecondsSince(t0));
      FORESIGHT_DEMAND(p.num_samples() == n);
    }
    (n == 50 ? e.positions_latency_50_ms : e.positions_latency_1000_ms) = median_ms(times);
  }
  return e;
}

}  // namespace foresight
