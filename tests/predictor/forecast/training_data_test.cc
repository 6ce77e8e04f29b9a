// Tests predictor/src/forecast/training_data.cc end to end with the trainer: on a real slice
// (one training subject, one action, a few epochs) training lowers the validation NLL, and the
// forecast beats zero velocity at 400 ms in 6D RMSE; the held-out split never overlaps training.
#include "foresight/predictor/training_data.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/test_util.h"
#include "foresight/predictor/gp.h"
#include "foresight/predictor/train.h"

namespace foresight {
namespace {

TrainingDataRequest SliceRequest() {
  TrainingDataRequest request;
  request.subjects = {"S1"};
  request.actions = {"walking"};
  request.val_from = "train";
  request.val_stride = 10;
  return request;
}

TEST(TrainingDataTest, HeldOutTailDoesNotOverlapTrainingWindows) {
  const PreparedTrainingData data = PrepareTrainingData(testing::DataRoot(), SliceRequest());
  EXPECT_EQ(data.training_files, (std::vector<std::string>{"S1/walking_1", "S1/walking_2"}));
  EXPECT_EQ(data.norm.num_groups(), data.train.num_groups());
  ASSERT_GT(data.val.num_windows(), 0);
  ASSERT_GT(data.train.num_windows(), 10 * data.val.num_windows());
  // Every validation window starts at or after the end of every training window of its
  // sequence: no validation frame is ever a training target.
  const int span = data.train.input_size + data.train.output_size;
  for (std::int64_t v : data.val.window_starts) {
    for (std::int64_t t : data.train.window_starts) {
      const bool same_sequence_overlap = t < v + span && v < t + span;
      ASSERT_FALSE(same_sequence_overlap) << "train window " << t << ", val window " << v;
    }
  }
  EXPECT_NE(data.validation.find("no test subjects"), std::string::npos);
}

TEST(TrainingDataTest, TrainingOnARealSliceBeatsZeroVelocity) {
  const PreparedTrainingData data = PrepareTrainingData(testing::DataRoot(), SliceRequest());
  GpConfig config;
  config.num_inducing = 10;
  GpParameters params(config, data.norm.num_groups());
  TrainOptions options;
  options.minibatch_size = 256;
  options.max_epochs = 8;
  options.warmup_epochs = 1;
  options.seed = 3;
  InitializeGpParameters(options, data.train, &params);
  std::vector<std::int64_t> val(data.val.num_windows());
  for (std::size_t i = 0; i < val.size(); ++i) val[i] = static_cast<std::int64_t>(i);
  const double nll_before = CalcMeanNll(params, data.val, val);
  const TrainSummary summary = Train(options, data.train, &params);
  ASSERT_NE(summary.status, TrainStatus::kFailed) << summary.message;
  const double nll_after = CalcMeanNll(params, data.val, val);
  EXPECT_LT(nll_after, nll_before - 0.1) << "before " << nll_before << ", after " << nll_after;

  // 6D RMSE (normalised units) at 400 ms = step 10, over all groups and validation windows.
  const GpPredictor predictor(params);
  GpPrediction p(config);
  const int H = config.input_size, k = 10;
  double se_gp = 0, se_zero = 0;
  long n = 0;
  for (std::int64_t s : data.val.window_starts) {
    for (int g = 0; g < data.val.num_groups(); ++g) {
      const Eigen::VectorXd x = data.val.series.row(g).segment(s, H).transpose().cast<double>();
      const double truth = data.val.series(g, s + H + k - 1);
      predictor.Predict(g, x, &p);
      se_gp += std::pow(p.mean(k - 1) - truth, 2);
      se_zero += std::pow(x(H - 1) - truth, 2);
      ++n;
    }
  }
  const double rmse_gp = std::sqrt(se_gp / n), rmse_zero = std::sqrt(se_zero / n);
  EXPECT_LT(rmse_gp, rmse_zero) << "GP " << rmse_gp << " vs zero velocity " << rmse_zero;
}

}  // namespace
}  // namespace foresight
