// Tests predictor/src/metrics/mean_angle_error.cc on real data: the zero-velocity baseline
// (repeat the last observed frame) on the 256 P2 windows of S5 walking, eating and smoking must
// reproduce the verified check values of evaluation.md 7.4 to two decimals, and the first 8 of
// those windows in Martinez et al.'s original form (no wrap, truth-varying dimensions only) their
// published Table 1 row. This exercises the Euler conversion, the wrap, the zeroed joints, the
// dimension filter and the per-action mean end to end.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <map>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "common/test_util.h"
#include "foresight/predictor/metrics.h"
#include "foresight/predictor/motion_io.h"
#include "foresight/predictor/rotation.h"
#include "foresight/predictor/skeleton.h"

namespace foresight {
namespace {

/// NumPy RandomState.randint(lo, hi) on MT19937 (evaluation.md 6.2): masked rejection sampling.
int NumpyRandint(std::mt19937* rng, int lo, int hi) {
  const std::uint32_t range = static_cast<std::uint32_t>(hi - lo - 1);
  std::uint32_t mask = range;
  for (int shift = 1; shift < 32; shift *= 2) mask |= mask >> shift;
  std::uint32_t v;
  do {
    v = static_cast<std::uint32_t>((*rng)()) & mask;
  } while (v > range);
  return lo + static_cast<int>(v);
}

/// The 25 Hz local joint rotations R_PJ of one recording: frames x 32.
std::vector<std::vector<Eigen::Matrix3d>> LoadRotations25Hz(const std::string& action,
                                                            int subaction) {
  const Motion motion = ReadMotion(testing::DataRoot(), {"S5", action, subaction});
  std::vector<std::vector<Eigen::Matrix3d>> frames;
  for (int f = 0; f < motion.num_frames(); f += 2) {  // keep the even 50 Hz frames
    std::vector<Eigen::Matrix3d> R(kNumJoints);
    for (int j = 0; j < kNumJoints; ++j) {
      R[j] = ExpmapToRotation(motion.values.col(f).segment<3>(3 + 3 * j));
    }
    frames.push_back(std::move(R));
  }
  return frames;
}

struct ActionResult {
  std::vector<std::pair<int, int>> first_draws;  ///< (subaction, s) of the first 6 windows
  Eigen::VectorXd at_report_frames;              ///< (8) mean MAE at kMaeReportFrames [rad]
};

/// Zero-velocity MAE over the 256 windows of an S5 action, evaluated at the report frames only
/// (the error of a frame does not depend on the others), computed once per action.
const ActionResult& ZeroVelocity(const std::string& action) {
  static std::map<std::string, ActionResult> cache;
  if (auto it = cache.find(action); it != cache.end()) return it->second;
  ActionResult result;
  const auto sub1 = LoadRotations25Hz(action, 1);
  const auto sub2 = LoadRotations25Hz(action, 2);
  std::mt19937 rng(1234567890);
  MeanAngleErrorAccumulator accumulator;
  int window = 0;
  for (int i = 0; i < 128; ++i) {
    for (const auto* frames : {&sub1, &sub2}) {
      const int s = NumpyRandint(&rng, 16, static_cast<int>(frames->size()) - 150);
      if (result.first_draws.size() < 6) result.first_draws.push_back({frames == &sub1 ? 1 : 2, s});
      // Input [s, s + 50), target [s + 50, s + 75); the prediction repeats frame s + 49.
      std::vector<Eigen::Matrix3d> truth, predicted;
      for (const int frame : kMaeReportFrames) {
        const auto& target = (*frames)[s + 50 + frame - 1];
        truth.insert(truth.end(), target.begin(), target.end());
        const auto& last = (*frames)[s + 49];
        predicted.insert(predicted.end(), last.begin(), last.end());
      }
      accumulator.Add(window++, action,
                      CalcEulerAngleErrors(truth, predicted, kMaeReportFrames.size()));
    }
  }
  const MeanAngleErrorSummary summary = accumulator.Finalize();
  EXPECT_EQ(summary.num_windows.at(0), 256);
  result.at_report_frames = summary.table_mean;
  return cache.emplace(action, std::move(result)).first->second;
}

// The first 8 of the 256 windows, MA's original form: no wrap, only the Euler dimensions whose
// truth varies over the window (std > 1e-4), all 25 frames.
Eigen::VectorXd ZeroVelocityMaForm(const std::string& action, bool wrap = false) {
  const auto sub1 = LoadRotations25Hz(action, 1);
  const auto sub2 = LoadRotations25Hz(action, 2);
  std::mt19937 rng(1234567890);
  MeanAngleErrorOptions options;
  options.wrap = wrap;
  options.min_truth_std = 1e-4;
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(25);
  for (int i = 0; i < 4; ++i) {
    for (const auto* frames : {&sub1, &sub2}) {
      const int s = NumpyRandint(&rng, 16, static_cast<int>(frames->size()) - 150);
      std::vector<Eigen::Matrix3d> truth, predicted;
      for (int t = 0; t < 25; ++t) {
        const auto& target = (*frames)[s + 50 + t];
        truth.insert(truth.end(), target.begin(), target.end());
        const auto& last = (*frames)[s + 49];
        predicted.insert(predicted.end(), last.begin(), last.end());
      }
      sum += CalcEulerAngleErrors(truth, predicted, 25, options);
    }
  }
  return sum / 8.0;
}

TEST(MeanAngleErrorDataTest, ZeroVelocityMaFormReproducesMartinezTable1) {
  // evaluation.md 7.4, 8 windows, at 80, 160, 320, 400, 560 and 1000 ms.
  const std::vector<int> frames = {2, 4, 8, 10, 14, 25};
  const std::vector<std::pair<std::string, std::vector<double>>> table = {
      {"walking", {0.39, 0.68, 0.99, 1.15, 1.35, 1.32}},
      {"eating", {0.27, 0.48, 0.73, 0.86, 1.04, 1.38}},
      {"smoking", {0.26, 0.48, 0.97, 0.95, 1.02, 1.69}},
  };
  for (const auto& [action, expected] : table) {
    const Eigen::VectorXd err = ZeroVelocityMaForm(action);
    for (std::size_t i = 0; i < frames.size(); ++i) {
      EXPECT_NEAR(err[frames[i] - 1], expected[i], 0.005 + 1e-9)
          << action << " at frame " << frames[i];
    }
  }
}

TEST(MeanAngleErrorDataTest, TheWrapMattersForPhoning) {
  // evaluation.md 7.4: S5 phoning, 8 windows, zero velocity at 320 ms.
  EXPECT_NEAR(ZeroVelocityMaForm("phoning", false)[7], 1.65, 0.005 + 1e-9);
  EXPECT_NEAR(ZeroVelocityMaForm("phoning", true)[7], 1.57, 0.005 + 1e-9);
}

TEST(MeanAngleErrorDataTest, WindowDrawsMatchTheSpecCheckValues) {
  const std::vector<std::pair<int, int>>& draws = ZeroVelocity("walking").first_draws;
  const std::vector<std::pair<int, int>> expected = {{1, 1087}, {2, 955}, {1, 1145},
                                                     {2, 332},  {1, 660}, {2, 304}};
  EXPECT_EQ(draws, expected);
}

TEST(MeanAngleErrorDataTest, ZeroVelocityReproducesThe256WindowTable) {
  // evaluation.md 7.4, decided form (wrap, ZYX, 256 windows), at 80 ... 1000 ms.
  const std::vector<std::pair<std::string, std::vector<double>>> table = {
      {"walking", {0.43, 0.78, 1.23, 1.34, 1.50, 1.56, 1.58, 1.55}},
      {"eating", {0.28, 0.53, 0.89, 1.03, 1.18, 1.33, 1.44, 1.49}},
      {"smoking", {0.30, 0.53, 0.88, 1.03, 1.23, 1.38, 1.52, 1.62}},
  };
  for (const auto& [action, expected] : table) {
    const Eigen::VectorXd& at = ZeroVelocity(action).at_report_frames;
    for (int i = 0; i < 8; ++i) {
      EXPECT_NEAR(at[i], expected[i], 0.005 + 1e-9)
          << action << " at frame " << kMaeReportFrames[i];
    }
  }
}

}  // namespace
}  // namespace foresight
