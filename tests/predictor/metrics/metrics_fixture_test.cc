// Tests every P1 metric of predictor/src/metrics/ (kde_nll.cc, crps.cc, coverage.cc,
// trajectory.cc, probabilistic.cc) against ../shared/fixtures/metrics_small.json: scipy and numpy
// reference values for three synthetic cases (generic, clip, degenerate), at the tolerances of
// the fixtures' README.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "common/test_util.h"
#include "foresight/predictor/metrics.h"

namespace foresight {
namespace {

using testing::CompareMatrices;
using testing::CompareMatricesRelative;
using testing::FixturesDir;
using testing::JsonToMatrix;
using testing::JsonToVector;
using testing::LoadJson;

constexpr double kNllTolerance = 1e-9;        // max|a - b| / max(1, |b|), per entry
constexpr double kRelTolerance = 1e-10;       // CRPS, quantiles, ADE/FDE/APD, upsampling (relative)
constexpr double kCrpsZeroFloor = 1e-15;      // m, CRPS entries that are exactly 0
constexpr double kFractionTolerance = 1e-15;  // coverage fractions are k/48

void Flatten(const nlohmann::json& j, std::vector<double>* out) {
  if (j.is_array()) {
    for (const auto& e : j) Flatten(e, out);
  } else {
    out->push_back(j.get<double>());
  }
}

/// A (T x 16 x 3) field as a (T x 48) matrix, column 3p + c.
Eigen::MatrixXd FrameMatrix(const nlohmann::json& j) {
  std::vector<double> flat;
  Flatten(j, &flat);
  const int num_frames = static_cast<int>(j.size());
  Eigen::MatrixXd m(num_frames, static_cast<int>(flat.size()) / num_frames);
  for (int t = 0; t < m.rows(); ++t) {
    for (int k = 0; k < m.cols(); ++k) m(t, k) = flat[t * m.cols() + k];
  }
  return m;
}

struct Case {
  std::string name;
  PositionSamples samples;
  PositionTrajectory truth;
  nlohmann::json expected;
};

const std::vector<Case>& Cases() {
  static const std::vector<Case> cases = [] {
    const nlohmann::json fixture = LoadJson(FixturesDir() / "metrics_small.json");
    std::vector<Case> out;
    for (const auto& c : fixture["cases"]) {
      const int n = c["sizes"]["N"], t = c["sizes"]["T"], j = c["sizes"]["J"];
      std::vector<double> samples, truth;
      Flatten(c["samples"], &samples);
      Flatten(c["truth"], &truth);
      out.push_back({c["name"], PositionSamples(n, t, j, samples), PositionTrajectory(t, j, truth),
                     c["expected"]});
    }
    return out;
  }();
  return cases;
}

class MetricsFixtureTest : public ::testing::TestWithParam<int> {
 protected:
  const Case& c() const { return Cases().at(GetParam()); }
};

TEST_P(MetricsFixtureTest, KdeNllPerJoint) {
  const Eigen::MatrixXd nll = CalcKdeNllPerJoint(c().samples, c().truth);
  const Eigen::MatrixXd expected = JsonToMatrix(c().expected["kde_nll"]);
  ASSERT_EQ(nll.rows(), expected.rows());
  ASSERT_EQ(nll.cols(), expected.cols());
  for (int t = 0; t < nll.rows(); ++t) {
    for (int j = 0; j < nll.cols(); ++j) {
      EXPECT_LE(std::abs(nll(t, j) - expected(t, j)),
                kNllTolerance * std::max(1.0, std::abs(expected(t, j))))
          << c().name << " t = " << t << " j = " << j << ": " << nll(t, j) << " vs "
          << expected(t, j);
    }
  }
}

// The clipping is the library's (CalcProbabilisticWindowMetrics with options.kde.clip): its
// per-frame sums and its clipped count against the fixture's unclipped NLL clipped here, at the
// default 20 (also against the fixture's own clipped values), at a clip inside the case's range
// of values and with clipping off.
TEST_P(MetricsFixtureTest, KdeNllClipIsAppliedByTheLibrary) {
  const Eigen::MatrixXd expected = JsonToMatrix(c().expected["kde_nll"]);
  const Eigen::MatrixXd expected_clipped20 = JsonToMatrix(c().expected["kde_nll_clipped"]);
  ASSERT_EQ(expected_clipped20.rows(), expected.rows());
  ASSERT_EQ(expected_clipped20.cols(), expected.cols());
  std::vector<double> values(expected.data(), expected.data() + expected.size());
  std::sort(values.begin(), values.end());
  // Half way between two neighbouring values from the median on that are well apart, so that
  // which side a value falls on does not depend on the last digits.
  std::size_t i = values.size() / 2;
  while (i + 1 < values.size() && values[i + 1] - values[i] < 1e-3) ++i;
  ASSERT_LT(i + 1, values.size());
  const double inside = 0.5 * (values[i] + values[i + 1]);
  for (const double clip : {20.0, inside, std::numeric_limits<double>::infinity()}) {
    SCOPED_TRACE(c().name + ", clip " + std::to_string(clip));
    ProbabilisticMetricsOptions options;
    options.kde.clip = clip;
    options.compute_crps = false;
    options.compute_coverage = false;
    options.compute_trajectory = false;
    const ProbabilisticWindowMetrics m =
        CalcProbabilisticWindowMetrics(c().samples, c().truth, options);
    ASSERT_EQ(m.kde_nll_sum16.size(), expected.rows());
    ASSERT_EQ(m.kde_nll_sum14.size(), expected.rows());
    int num_clipped = 0;
    for (int t = 0; t < expected.rows(); ++t) {
      double sum16 = 0.0, sum14 = 0.0, tolerance = 0.0;
      for (int j = 0; j < expected.cols(); ++j) {
        const double e = std::min(expected(t, j), clip);
        if (clip == 20.0) {
          EXPECT_NEAR(e, expected_clipped20(t, j), 1e-12) << t << " " << j;
        }
        num_clipped += expected(t, j) > clip ? 1 : 0;
        sum16 += e;
        if (j != kHipPositions[0] && j != kHipPositions[1]) sum14 += e;
        tolerance += kNllTolerance * std::max(1.0, std::abs(e));
      }
      EXPECT_NEAR(m.kde_nll_sum16[t], sum16, tolerance) << "t = " << t;
      EXPECT_NEAR(m.kde_nll_sum14[t], sum14, tolerance) << "t = " << t;
    }
    EXPECT_EQ(m.num_kde_nll_clipped, num_clipped);
    if (clip == 20.0) {
      EXPECT_EQ(num_clipped, c().expected["n_clipped"].get<int>());
    }
  }
}

TEST_P(MetricsFixtureTest, WindowMetricsMatchSumsFractionsAndMeans) {
  ProbabilisticMetricsOptions options;
  options.horizons_frames = {2, c().samples.num_frames()};
  const ProbabilisticWindowMetrics m =
      CalcProbabilisticWindowMetrics(c().samples, c().truth, options);
  const Eigen::VectorXd sum16 = JsonToVector(c().expected["kde_nll_clipped_sum16"]);
  const Eigen::VectorXd sum14 = JsonToVector(c().expected["kde_nll_clipped_sum14"]);
  EXPECT_TRUE(CompareMatrices(m.kde_nll_sum16, sum16,
                              kNllTolerance * std::max(1.0, sum16.cwiseAbs().maxCoeff())));
  EXPECT_TRUE(CompareMatrices(m.kde_nll_sum14, sum14,
                              kNllTolerance * std::max(1.0, sum14.cwiseAbs().maxCoeff())));
  EXPECT_EQ(m.num_kde_nll_clipped, c().expected["n_clipped"].get<int>());

  EXPECT_TRUE(CompareMatricesRelative(
      m.crps16, JsonToVector(c().expected["crps_first_K_mean_per_frame"]), kRelTolerance));
  const std::vector<std::string> keys = {"50", "80", "95"};
  for (int l = 0; l < 3; ++l) {
    EXPECT_TRUE(CompareMatrices(m.coverage16.col(l),
                                JsonToVector(c().expected["coverage_fraction_per_frame"][keys[l]]),
                                kFractionTolerance))
        << "level " << keys[l];
  }
  // The horizon keys are h2 and h<T>.
  std::string last_key = std::to_string(c().samples.num_frames());
  last_key.insert(0, 1, 'h');  // (operator+ here trips a GCC 12 -Wrestrict false positive)
  const std::vector<std::string> horizons = {"h2", last_key};
  for (int h = 0; h < 2; ++h) {
    const auto& e = c().expected["trajectory"][horizons[h]];
    EXPECT_NEAR(m.trajectory[h].ade, e["ade"].get<double>(),
                kRelTolerance * e["ade"].get<double>());
    EXPECT_NEAR(m.trajectory[h].fde, e["fde"].get<double>(),
                kRelTolerance * e["fde"].get<double>());
    EXPECT_NEAR(m.trajectory[h].apd, e["apd"].get<double>(),
                kRelTolerance * e["apd"].get<double>());
    EXPECT_NEAR(m.trajectory_upsampled[h].ade, e["ade_up"].get<double>(),
                kRelTolerance * e["ade_up"].get<double>());
    EXPECT_NEAR(m.trajectory_upsampled[h].apd, e["apd_up"].get<double>(),
                kRelTolerance * e["apd_up"].get<double>());
    EXPECT_EQ(m.trajectory_upsampled[h].fde, m.trajectory[h].fde) << "FDE is never upsampled";
  }
}

TEST_P(MetricsFixtureTest, CrpsFirstKAndAllN) {
  for (const auto& [key, num_samples] :
       std::vector<std::pair<std::string, int>>{{"crps_first_K", 50}, {"crps_all_N", 0}}) {
    const Eigen::MatrixXd crps = CalcCrpsPerCoordinate(c().samples, c().truth, num_samples);
    const Eigen::MatrixXd expected = FrameMatrix(c().expected[key]);
    EXPECT_TRUE(CompareMatricesRelative(crps, expected, kRelTolerance)) << key;
    for (int t = 0; t < crps.rows(); ++t) {
      for (int k = 0; k < crps.cols(); ++k) {
        if (std::abs(expected(t, k)) <= kCrpsZeroFloor) {
          EXPECT_NEAR(crps(t, k), expected(t, k), kCrpsZeroFloor) << key << " " << t << " " << k;
        }
      }
    }
  }
}

TEST_P(MetricsFixtureTest, QuantilesAndCoverageIndicators) {
  for (const auto& [key, q] : std::vector<std::pair<std::string, double>>{{"0.250", 0.25},
                                                                          {"0.750", 0.75},
                                                                          {"0.100", 0.1},
                                                                          {"0.900", 0.9},
                                                                          {"0.025", 0.025},
                                                                          {"0.975", 0.975}}) {
    EXPECT_TRUE(CompareMatricesRelative(CalcSampleQuantiles(c().samples, q),
                                        FrameMatrix(c().expected["quantiles"][key]), kRelTolerance))
        << "q = " << key;
  }
  for (const auto& [key, level] : std::vector<std::pair<std::string, double>>{
           {"covered_50", 0.5}, {"covered_80", 0.8}, {"covered_95", 0.95}}) {
    const Eigen::MatrixXi covered = CalcCoverageIndicators(c().samples, c().truth, level);
    const Eigen::MatrixXd expected = FrameMatrix(c().expected[key]);
    EXPECT_TRUE(CompareMatrices(covered.cast<double>(), expected, 0.0)) << key;
  }
}

TEST_P(MetricsFixtureTest, TrajectoryMetricsRawAndUpsampled) {
  for (const auto& [key, e] : c().expected["trajectory"].items()) {
    const int frames = e["frames"];
    TrajectoryMetricsOptions raw;
    raw.upsample = false;
    const TrajectoryMetrics r = CalcTrajectoryMetrics(c().samples, c().truth, frames, raw);
    const TrajectoryMetrics u = CalcTrajectoryMetrics(c().samples, c().truth, frames, {});
    for (const auto& [name, value, expected] : std::vector<std::tuple<std::string, double, double>>{
             {"ade", r.ade, e["ade"]},
             {"fde", r.fde, e["fde"]},
             {"apd", r.apd, e["apd"]},
             {"ade_up", u.ade, e["ade_up"]},
             {"apd_up", u.apd, e["apd_up"]},
             {"fde (upsampling on)", u.fde, e["fde"]}}) {
      EXPECT_NEAR(value, expected, kRelTolerance * std::abs(expected))
          << c().name << " " << key << " " << name;
    }
  }
}

TEST_P(MetricsFixtureTest, TruthUpsampled) {
  const Eigen::MatrixXd truth(
      Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
          c().truth.data(), c().truth.num_frames(), c().truth.num_joints() * 3));
  EXPECT_TRUE(CompareMatricesRelative(
      UpsampleTrajectory(truth), JsonToMatrix(c().expected["truth_upsampled_48"]), kRelTolerance));
}

INSTANTIATE_TEST_SUITE_P(AllCases, MetricsFixtureTest, ::testing::Values(0, 1, 2),
                         [](const ::testing::TestParamInfo<int>& info) {
                           return Cases().at(info.param).name;
                         });

TEST(MetricsFixtureDegenerateTest, HipsGiveTheJitterClosedForm) {
  const Case& c = Cases().at(2);
  ASSERT_EQ(c.name, "degenerate");
  const Eigen::MatrixXd nll = CalcKdeNllPerJoint(c.samples, c.truth);
  const double closed_form = 1.5 * std::log(2.0 * std::numbers::pi * 1e-14);
  EXPECT_NEAR(closed_form, -45.59747135326094, 1e-13);
  for (int t = 0; t < nll.rows(); ++t) {
    EXPECT_NEAR(nll(t, 0), closed_form, 1e-12);
    EXPECT_NEAR(nll(t, 3), closed_form, 1e-12);
    EXPECT_GT(nll(t, 5), 1e7) << "1 mm off against a 1e-7 m kernel";
  }
}

}  // namespace
}  // namespace foresight
